# sidestep-cell's end-to-end board with the safety controller: config3's
# door card (boards/cells/paper-c3-door-card.yaml) over KST at 25 Hz, the
# laser person, and a SICK Flexi Soft behind its FX0-GCAN gateway on vcan0
# (inside the qemu VM: tests/vm/cell_vm.sh gateway). The bits are not the
# emulator's defaults, so that the board's map is what the test exercises:
# the e-stop is module 1's input bit 0 (TxPDO1 byte 4), the protective stop
# logic result 0's bit 3, the acknowledge button module 1's bit 5, reduced
# speed TxPDO2 byte 0 bit 0.
name: e2e-c3-gateway-kst
rate_hz: 25
robot: {model: iiwa7, flange: media_flange_electric, tool_m: [0, 0, 0.10], q0_deg: [-35, 40, 0, -80, 0, 60, 0]}
path:
  - {type: line, from: [0.45, -0.35, 0.70], to: [0.62, -0.05, 0.50], speed_mps: 0.20, avoidance: true}
  - {type: arc, to: [0.77, 0.10, 0.50], centre: [0.62, 0.10, 0.50], speed_mps: 0.05, avoidance: false}
  - {type: line, to: [0.45, 0.35, 0.70], speed_mps: 0.20, avoidance: true}
hold_goal_in_safety_zone: true   # the paper's automotive algorithm
floor_z_m: -0.85
devices:
  robot: {type: kst, address: 127.0.0.1}
  laser: {type: sick_tim, address: 127.0.0.1}
  safety: {type: flexisoft_gcan, address: "can:vcan0", stale_after_s: 0.05}
safety_io:
  gateway_node: 5
  master_node: 1
  sync_ms: 10
  bits:
    emergency_stop: {pdo: 1, byte: 4, bit: 0}
    protective_stop: {pdo: 1, byte: 0, bit: 3}
    acknowledge: {pdo: 1, byte: 4, bit: 5}
    reduced_speed: {pdo: 2, byte: 0, bit: 0}
layout: {rt_cpu: -1, rt_priority: 80, io_cpu: -1}
