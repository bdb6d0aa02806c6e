#!/usr/bin/env python3
"""The replay page in a real browser: Debian's chromium, headless, driven by
selenium (python3-selenium with chromium-driver).

  replay_check.py SIDESTEP_SIM SIDESTEP_REPLAY WORKDIR [SCREENSHOT_DIR]

1. sidestep-sim runs config3 (25 Hz) with its plots: it writes replay.html.
2. The page loads from the file system with no console errors.
3. After "Closest approach", a screenshot shows the robot and the person
   where the trace puts them: the capsules at the closest approach are read
   here from capsules.csv, projected through the page's camera, and the
   screenshot's pixels there must be the robot's orange and the person's
   blue (and the background elsewhere).
4. Scrubbing (the slider) changes the frame and the picture.
5. The d_min plot's cursor (magenta) sits at the x of the frame's time, at
   the start, at the closest approach and at the end.
6. sidestep-replay on the trace alone (a cell's log: no capsules) writes a
   page that loads without errors.

Without chromium, chromedriver or selenium the check prints SKIPPED and
exits 77 (ctest: skipped, never passed).
"""

import csv
import io
import json
import os
import shutil
import subprocess
import sys
import time

SKIP = 77


def fail(msg):
    print(f"replay check: FAIL: {msg}")
    sys.exit(1)


def main():
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    sim, replay, work = sys.argv[1:4]
    shots = sys.argv[4] if len(sys.argv) > 4 else work
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    driver_bin = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.common.by import By
        from PIL import Image
    except ImportError as e:
        print(f"replay check: SKIPPED: {e} (python3-selenium, python3-pil)")
        return SKIP
    if not (os.path.exists(chromium) and os.path.exists(driver_bin)):
        print("replay check: SKIPPED: chromium or chromedriver is not installed (Debian: chromium chromium-driver)")
        return SKIP

    os.makedirs(work, exist_ok=True)
    os.makedirs(shots, exist_ok=True)
    # 1. The simulation writes the page.
    run = os.path.join(work, "config3")
    shutil.rmtree(run, ignore_errors=True)
    r = subprocess.run([sim, "--scenario", "config3", "--rate", "25", "--out", run, "--quiet"],
                       capture_output=True, text=True)
    page = os.path.join(run, "replay.html")
    if not os.path.exists(page):
        fail(f"sidestep-sim wrote no replay.html (exit {r.returncode}): {r.stdout}{r.stderr}")

    with open(os.path.join(run, "trace.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    d = [float(x["d_min_m"]) for x in rows]
    closest = min(range(len(rows)), key=lambda i: d[i] if d[i] >= 0 else 1e9)
    t_closest = rows[closest]["t_s"]
    robot, person = [], []
    with open(os.path.join(run, "capsules.csv"), newline="") as f:
        for c in csv.DictReader(f):
            if c["t_s"] != t_closest:
                continue
            cap = [float(c[k]) for k in ("ax_m", "ay_m", "az_m", "bx_m", "by_m", "bz_m", "radius_m")]
            (robot if c["body"] == "robot" else person).append(cap)
    if len(robot) < 3 or len(person) != 5:
        fail(f"capsules.csv at t = {t_closest}: {len(robot)} robot and {len(person)} person capsules")

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
              "--force-device-scale-factor=1"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(driver_bin), options=opts)
    checks = 0
    try:
        def load(path):
            drv.get("file://" + os.path.abspath(path))
            for _ in range(100):
                if drv.execute_script("return window.sidestepReplay && (window.sidestepReplay.ready || "
                                      "window.sidestepReplay.error)"):
                    break
                time.sleep(0.1)
            err = drv.execute_script("return window.sidestepReplay ? window.sidestepReplay.error : 'no hook'")
            if err:
                fail(f"{path}: the page reports: {err}")
            logs = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
            if logs:
                fail(f"{path}: console errors: {logs}")

        # 2. Loads, no console errors.
        load(page)
        checks += 1
        n = drv.execute_script("return window.sidestepReplay.frameCount")
        ci = drv.execute_script("return window.sidestepReplay.closestIndex")
        if abs(drv.execute_script("return window.sidestepReplay.time(arguments[0])", ci) - float(t_closest)) > 1e-3:
            fail("the page's closest approach is not the trace's")

        canvas = drv.find_element(By.CSS_SELECTOR, "#view canvas")
        plot = drv.find_element(By.ID, "plot-dmin")

        def shot():
            return Image.open(io.BytesIO(drv.get_screenshot_as_png())).convert("RGB")

        def kind(img, x, y):
            """'robot', 'person', 'background' or 'other' for the 5x5 pixels around (x, y), by majority."""
            votes = {}
            for dx in range(-2, 3):
                for dy in range(-2, 3):
                    px, py = int(x) + dx, int(y) + dy
                    if not (0 <= px < img.width and 0 <= py < img.height):
                        continue
                    r, g, b = img.getpixel((px, py))
                    if r > 130 and b < 90 and r > g + 30:
                        k = "robot"
                    elif b > 90 and b > r + 50:
                        k = "person"
                    elif r > 225 and g > 225 and b > 225:
                        k = "background"
                    else:
                        k = "other"
                    votes[k] = votes.get(k, 0) + 1
            return max(votes, key=votes.get) if votes else "other"

        def on_screen(p):
            q = drv.execute_script("return window.sidestepReplay.project(arguments[0], arguments[1], arguments[2])",
                                   *p)
            return canvas.location["x"] + q["x"], canvas.location["y"] + q["y"]

        def mid(c):
            return [(c[0] + c[3]) / 2, (c[1] + c[4]) / 2, (c[2] + c[5]) / 2]

        # 3. The closest approach: robot and person where the trace puts them.
        drv.find_element(By.ID, "closest").click()
        time.sleep(0.3)
        if drv.execute_script("return window.sidestepReplay.frame()") != ci:
            fail("the closest-approach button did not go to the closest approach")
        img = shot()
        img.save(os.path.join(shots, "replay-config3-closest.png"))
        robot_hits = [kind(img, *on_screen(mid(c))) for c in robot]
        person_hits = [kind(img, *on_screen(mid(c))) for c in person]
        print(f"replay check: at the closest approach (t = {t_closest} s) robot capsule midpoints: {robot_hits}")
        print(f"replay check: person capsule midpoints: {person_hits}")
        if robot_hits.count("robot") < 3:
            fail(f"the robot is not where the trace puts it: {robot_hits}")
        if person_hits.count("person") < 3:
            fail(f"the person is not where the trace puts them: {person_hits}")
        # A control: the 3D view's top left corner (above the floor's horizon) is background.
        if kind(img, canvas.location["x"] + 8, canvas.location["y"] + 8) != "background":
            fail("the 3D view's top left corner is not background")
        checks += 1

        # 5 (first part). The plot's cursor at the closest approach.
        def cursor_x(img):
            x0, y0 = plot.location["x"], plot.location["y"]
            w, h = plot.size["width"], plot.size["height"]
            cols = [x for x in range(x0, x0 + w)
                    if sum(1 for y in range(y0 + 20, y0 + h - 20, 4)
                           if (lambda p: p[0] > 200 and p[1] < 80 and p[2] > 200)(img.getpixel((x, y)))) > 5]
            if not cols:
                fail("no cursor in the d_min plot")
            return sum(cols) / len(cols) - x0

        x_closest = cursor_x(img)

        # 4. Scrubbing: the slider to the start changes the frame and the picture.
        drv.execute_script("const s = document.getElementById('scrub'); s.value = '0';"
                           "s.dispatchEvent(new Event('input'));")
        time.sleep(0.3)
        if drv.execute_script("return window.sidestepReplay.frame()") != 0:
            fail("the slider did not change the frame")
        img0 = shot()
        img0.save(os.path.join(shots, "replay-config3-start.png"))
        moved = sum(1 for c in robot + person if kind(img0, *on_screen(mid(c))) != kind(img, *on_screen(mid(c))))
        if moved == 0:
            fail("scrubbing to the start left every capsule midpoint as it was")
        x_start = cursor_x(img0)
        drv.execute_script("window.sidestepReplay.seek(arguments[0])", n - 1)
        time.sleep(0.3)
        x_end = cursor_x(shot())
        checks += 1

        # 5. The cursor follows the scene: linear in the frame's time.
        t0 = drv.execute_script("return window.sidestepReplay.time(0)")
        t1 = drv.execute_script("return window.sidestepReplay.time(arguments[0])", n - 1)
        expected = x_start + (float(t_closest) - t0) / (t1 - t0) * (x_end - x_start)
        print(f"replay check: cursor at x = {x_start:.1f} (start), {x_closest:.1f} (closest; expected "
              f"{expected:.1f}), {x_end:.1f} (end) px")
        if not (x_end - x_start > 200 and abs(x_closest - expected) <= 2.5):
            fail("the plot's cursor does not follow the scene")
        checks += 1

        # 6. sidestep-replay on a trace alone (a cell's log).
        log = os.path.join(work, "cell-log")
        shutil.rmtree(log, ignore_errors=True)
        os.makedirs(log)
        shutil.copy(os.path.join(run, "trace.csv"), log)
        r = subprocess.run([replay, log], capture_output=True, text=True)
        if r.returncode != 0 or not os.path.exists(os.path.join(log, "replay.html")):
            fail(f"sidestep-replay on a trace alone: {r.stdout}{r.stderr}")
        load(os.path.join(log, "replay.html"))
        checks += 1
        r = subprocess.run([replay, os.path.join(work, "no-such-run")], capture_output=True, text=True)
        if r.returncode != 1 or "no trace.csv" not in r.stderr:
            fail(f"sidestep-replay on a directory without a trace: exit {r.returncode}, {r.stderr}")
        checks += 1

        # 7. A campaign's summary page, its runs linked to their replays.
        camp = os.path.join(work, "campaign")
        shutil.rmtree(camp, ignore_errors=True)
        r = subprocess.run([sim, "--scenario", "config3", "--rate", "25", "--runs", "3", "--seed", "1", "--out", camp,
                            "--quiet"], capture_output=True, text=True)
        summary_page = os.path.join(camp, "campaign.html")
        if not os.path.exists(summary_page):
            fail(f"the campaign wrote no campaign.html (exit {r.returncode}): {r.stdout}{r.stderr}")
        drv.get("file://" + os.path.abspath(summary_page))
        time.sleep(0.5)
        if drv.execute_script("return window.sidestepCampaign && window.sidestepCampaign.runs") != 3:
            fail("the campaign page did not load its three runs")
        logs = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
        if logs:
            fail(f"campaign.html: console errors: {logs}")
        links = [a.get_attribute("href") for a in drv.find_elements(By.CSS_SELECTOR, "#runs a")]
        if len(links) != 3 or not links[1].endswith("replay-1/replay.html"):
            fail(f"the campaign page's replay links: {links}")
        r = subprocess.run([sim, "--scenario", "config3", "--rate", "25", "--runs", "3", "--seed", "1", "--replay", "1",
                            "--out", os.path.join(camp, "replay-1"), "--quiet"], capture_output=True, text=True)
        load(links[1][len("file://"):])
        checks += 1
    finally:
        drv.quit()
    print(f"replay check: PASS, {checks} checks in chromium "
          f"({json.dumps(drv.capabilities.get('browserVersion', '?'))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
