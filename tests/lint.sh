#!/usr/bin/env bash
# Format and static checks on the C++ files a change touches: every C++
# file added or changed since the base, plus untracked ones, must be
# clang-format clean (.clang-format); those outside tests/ that are in
# build/host-release's (else build/host-debug's) compile_commands.json
# must pass clang-tidy
# (.clang-tidy, warnings are errors). The base is
# SIDESTEP_LINT_BASE if set, else the newest commit older than 4 hours
# (what a session submits is younger; older commits were linted when they
# were submitted), but never older than the commit that adopted
# .clang-format. Called by
# tests/run.sh after the host-release build; run by hand the same way:
#   bash tests/lint.sh              (the changed files)
#   SIDESTEP_LINT_BASE=HEAD~3 bash tests/lint.sh
set -euo pipefail
cd "$(dirname "$0")/.."
dbs=(build/host-release build/host-debug)
adopted=$(git log --diff-filter=A --format=%H -- .clang-format 2>/dev/null | tail -1)
recent=$(git rev-list -1 --before='4 hours ago' HEAD 2>/dev/null || true)
base=${SIDESTEP_LINT_BASE:-$adopted}
if [ -z "${SIDESTEP_LINT_BASE:-}" ] && [ -n "$recent" ] && [ -n "$adopted" ] &&
   git merge-base --is-ancestor "$adopted" "$recent" 2>/dev/null; then
  base=$recent
fi
if [ -z "$base" ]; then
  echo "lint: no git history to compare with; checking every tracked C++ file"
  mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' 2>/dev/null || find core hal drivers boards tests fuzz -name '*.[ch]pp')
else
  mapfile -t files < <({ git diff --name-only --diff-filter=ACMR "$base" -- '*.cpp' '*.hpp' '*.h';
                         git ls-files --others --exclude-standard -- '*.cpp' '*.hpp' '*.h'; } | sort -u)
fi
echo "lint: ${#files[@]} changed C++ file(s) since ${base:-the start}"
((${#files[@]} == 0)) && { echo "lint: nothing to check"; exit 0; }

status=0
for f in "${files[@]}"; do
  [ -f "$f" ] || continue
  if ! clang-format-14 --dry-run -Werror "$f" 2>/dev/null; then
    echo "lint: $f is not clang-format clean (clang-format-14 -i $f)"
    status=1
  fi
done

# The core's functions stay short enough to read as the paper's equations
# (every file, not only the changed ones: it takes milliseconds).
if ! python3 tests/function_length.py 120 core; then
  echo "lint: a function in core/ is longer than 120 lines (above)"
  status=1
fi

tidy=()
for f in "${files[@]}"; do
  # clang-tidy on the product code (core, hal, drivers, boards, fuzz): the
  # tests are format-checked only (their clang-tidy runs cost a minute of
  # the CI budget and checked test scaffolding). A file the host-release
  # build leaves out (the tools, in tests/run.sh's) is checked with
  # host-debug's compile commands.
  case "$f" in tests/*) continue ;; esac
  case "$f" in *.cpp) ;; *) continue ;; esac
  for d in "${dbs[@]}"; do
    if [ -f "$d/compile_commands.json" ] && grep -q "\"file\": \"$(pwd)/$f\"" "$d/compile_commands.json"; then
      tidy+=("$d $f")
      break
    fi
  done
done
echo "lint: clang-tidy on ${#tidy[@]} translation unit(s)"
if ((${#tidy[@]} > 0)); then
  if ! printf '%s\n' "${tidy[@]}" | xargs -P "$(nproc)" -L 1 sh -c 'clang-tidy-14 --quiet -p "$0" "$1"'; then
    echo "lint: clang-tidy found problems (above)"
    status=1
  fi
fi
if ((status == 0)); then echo "lint: clean"; fi
exit "$status"
