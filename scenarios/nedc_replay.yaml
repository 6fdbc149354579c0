# The NEDC bench without the driver: the pedals of a recorded run replayed from its results.mf4.
#
# Record a run at every step first (the pedals are then in results.mf4 at 1 ms):
#
#   orchestrate scenarios/nedc.yaml --set record.interval=0.001 --out results/nedc_every_step
#   orchestrate scenarios/nedc_replay.yaml
#
# The powertrain, road load and test bed then run exactly as in the recorded run (every output
# bit for bit: tests/test_tables.py). In that run the driver was stepped first, so the
# powertrain used over [t, t + 1 ms] the pedal the driver had output at t + 1 ms; the recording
# stamps that value t + 1 ms, hence time_shift: -0.001 (docs/scenarios.md#inputs-from-tables).
# A trace recorded at 10 ms, or measured on a real bench, is interpolated between its rows.
name: nedc_replay
description: NEDC bench (nedc.yaml) driven by the recorded pedals of an earlier run
step: 0.001
stop_time: 1180

fmus:
  powertrain:
    fmu: ../fmus/EvPowertrain.fmu
    contract: powertrain
    parameters:
      torque_max: 300.0
      power_max: 100000.0
      regen: true
      regen_torque_max: 150.0
      regen_power_max: 60000.0
      time_constant: 0.01
  roadload:
    fmu: ../fmus/RoadLoad.fmu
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
    start:
      grade: 0.0
  testbed:
    fmu: ../fmus/TestBed.fmu
    parameters:
      inertia: 0.5
      damping: 0.05
      dyno_time_constant: 0.002
      meter_sample_rate: 100.0
      meter_range: 1000.0

inputs:
  - file: ../results/nedc_every_step/results.mf4
    to: {driver.accel_pedal: powertrain.accel_pedal, driver.brake_pedal: powertrain.brake_pedal}
    time_shift: -0.001
  - file: ../results/nedc_every_step/results.mf4
    channel: driver.brake_pedal
    to: roadload.brake_pedal
    time_shift: -0.001

connections:
  - powertrain.shaft_torque -> testbed.shaft_torque
  - roadload.dyno_torque_cmd -> testbed.dyno_torque_cmd
  - testbed.dyno_speed -> powertrain.shaft_speed
  - testbed.dyno_speed -> roadload.dyno_speed
  - testbed.torque_meas -> roadload.shaft_torque_meas

record:
  interval: 0.01

metrics:
  dyno_speed: {reference: roadload.omega_cm, actual: testbed.dyno_speed}
  torque: {reference: roadload.resistance_torque, actual: powertrain.shaft_torque}
  distance: roadload.distance
