# NEDC with the bench in the loop: the test-bed controller (driver, road-load simulation) runs
# here, in real time, and the CAN bridge stands where the plant (testbed + powertrain) stands in
# nedc.yaml. The bridge sends the dyno torque command and the pedals as the frames of
# dbc/testbed.dbc and returns the shaft speed and the torque meter from the frames it receives.
#
# Without a bench, the bench emulator plays the hardware (the same physics as nedc.yaml's plant):
#
#   python -m can_remote -i virtual -c bench -H 127.0.0.1 -p 54701 &
#   bench-emulator --interface remote --channel ws://127.0.0.1:54701/ --scenario scenarios/nedc.yaml &
#   orchestrate scenarios/nedc_hil.yaml
#
# On a real bench: --set bridge.interface=socketcan --set bridge.channel=can0 (docs/hil.md).
name: nedc_hil
description: NEDC, EV SUV (Table 1), bench in the loop over CAN (dbc/testbed.dbc), real time
cycle: nedc
step: 0.001

realtime:
  enabled: true
  overrun: warn          # count | warn | abort
  abort_after: 20        # with overrun: abort, 20 late steps in a row end the run
  block_steps: 10        # 10 ms blocks to the recorder: its work never stalls the schedule
  priority: 20           # SCHED_FIFO, as on a bench PC (root or CAP_SYS_NICE; else a warning)

limits:
  dyno_torque: {signals: [bridge.dyno_torque_cmd], max: 1500.0}   # N*m, the dyno drive's limit
  shaft_speed: {signals: [bridge.shaft_speed], max: 450.0}        # rad/s (4300 r/min; NEDC 358)
  torque_meter: {signals: [bridge.torque_meter], max: 1000.0}     # N*m, HBM T10F range
  faults: [bridge.fault]                                          # an RX timeout or a bus error

fmus:
  driver:
    fmu: ../fmus/Driver.fmu
    parameters:
      mass: 1745.0
      road_load_f0: 205.4
      road_load_f2: 0.5335
      drive_force_max: 3225.0      # 300 N*m * 4.35 / 0.4046 m
      drive_power_max: 100000.0
      brake_force_max: 5320.0      # 1500 N*m / 0.4046 m + 150 N*m * 4.35 / 0.4046 m
      kp: 1.0
      ki: 0.3
      preview: 0.5
  roadload:
    fmu: ../fmus/RoadLoad.fmu
    start: {grade: 0.0}    # flat road
    parameters:
      mass: 1745.0
      final_drive: 4.35
      rolling_coeff: 0.012
      frontal_area: 2.34
      drag_coeff: 0.38
      wheel_radius: 0.4046
      brake_torque_max: 1500.0
      bench_inertia: 0.5
      bench_damping: 0.05
      kp: 40.0
      ki: 1.0
      t1: 0.01
      t2: 0.02
      penalty: true
      compensation: true
  bridge:
    fmu: ../fmus/CanBridge.fmu
    parameters:
      interface: remote
      channel: ws://127.0.0.1:54701/
      bitrate: 1000000
      required_messages: DYNO_Feedback,DYNO_Status   # their timeout (50, 100 ms) is a fault
      tx_messages: TBC_DynoCommand,TBC_Pedals         # the EV bench has no engine motor
    start:
      dyno_mode: 1               # torque control
      dyno_speed_cmd: 0.0        # (speed mode only)
      engine_motor_enable: false # the EV bench has no engine motor
      engine_motor_torque_cmd: 0.0

connections:
  - driver.accel_pedal -> bridge.accel_pedal
  - driver.brake_pedal -> bridge.brake_pedal
  - driver.brake_pedal -> roadload.brake_pedal
  - roadload.dyno_torque_cmd -> bridge.dyno_torque_cmd
  - bridge.shaft_speed -> roadload.dyno_speed
  - bridge.torque_meter -> roadload.shaft_torque_meas
  - roadload.v_vehicle -> driver.v_vehicle

record:
  interval: 0.01
  # CSV in real time: the recorder gets a block every 10 ms, and appending one to results.mf4
  # costs asammdf about 0.3 ms, a third of a step; a CSV block is flushed at once and costs
  # little, and a crash of the bench PC loses at most those 10 ms.
  format: csv

metrics:
  velocity: {reference: driver.v_cycle, actual: roadload.v_vehicle}
  dyno_speed: {reference: roadload.omega_cm, actual: bridge.shaft_speed}
  distance: roadload.distance
