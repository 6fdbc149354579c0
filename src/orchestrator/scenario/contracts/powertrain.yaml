# The powertrain contract: what an FMU must offer to stand in the bench's powertrain slot
# (scenarios/nedc.yaml's `powertrain`). The test bed feeds it the driver's pedals and the shaft
# speed it holds, and takes the shaft torque. docs/contract.md is checked against this file.
name: powertrain
description: >-
  A powertrain on the dyno shaft, driven by the pedals: FMI 2.0 or 3.0 co-simulation, fixed 1 ms
  steps (in FMI 3 a Real is a Float64).
fmi_versions: ["2.0", "3.0"]
interface: CoSimulation
# The contract's units, defined as FMI defines units (SI base-unit exponents, factor, offset), so
# that an FMU whose variables are in other units of the same dimension (%, rpm, kN.m) can be
# converted to them (docs/contract.md).
units:
  "1": {}
  rad/s: {rad: 1, s: -1}
  N.m: {kg: 1, m: 2, s: -2}
variables:
  - name: accel_pedal
    causality: input
    type: Real
    unit: "1"
    meaning: accelerator pedal, 0 (released) to 1 (floored)
  - name: brake_pedal
    causality: input
    type: Real
    unit: "1"
    meaning: brake pedal, 0 to 1; the powertrain may regenerate on it (the friction brake is the road-load model's)
  - name: shaft_speed
    causality: input
    type: Real
    unit: rad/s
    meaning: speed of the output shaft, held by the dyno (positive forward)
  - name: shaft_torque
    causality: output
    type: Real
    unit: N.m
    meaning: true torque the powertrain puts on the output shaft (positive drives the vehicle forward)
