<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="CEvPowertrain3"
  instantiationToken="{3f0c9a2e-6d41-4b7a-9e15-c8a2d0b7e643}"
  description="EV drive motor written in C against the FMI 3.0 headers, ports named and scaled as a supplier's (throttle %, engine_speed rpm, output_torque kN.m): the equations of CEvPowertrain"
  author="software test bed"
  license="MIT"
  generationTool="hand-written C (c/ev_powertrain3)"
  variableNamingConvention="flat">
  <CoSimulation
    modelIdentifier="CEvPowertrain3"
    canHandleVariableCommunicationStepSize="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    hasEventMode="false"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="%"><BaseUnit factor="0.01"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kN.m"><BaseUnit kg="1" m="2" s="-2" factor="1000"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rpm"><BaseUnit rad="1" s="-1" factor="0.10471975511965977"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="simulation time"/>
    <Float64 name="torque_max" valueReference="1" causality="parameter" variability="fixed" initial="exact" unit="N.m" min="0.0" start="300.0" description="motoring torque limit"/>
    <Float64 name="power_max" valueReference="2" causality="parameter" variability="fixed" initial="exact" unit="W" min="0.0" start="100000.0" description="motoring power limit"/>
    <Float64 name="regen_torque_max" valueReference="3" causality="parameter" variability="fixed" initial="exact" unit="N.m" min="0.0" start="150.0" description="regenerative torque at full brake pedal"/>
    <Float64 name="regen_power_max" valueReference="4" causality="parameter" variability="fixed" initial="exact" unit="W" min="0.0" start="60000.0" description="regenerative power limit"/>
    <Float64 name="regen_fade_speed" valueReference="5" causality="parameter" variability="fixed" initial="exact" unit="rad/s" min="1e-09" start="20.0" description="machine speed below which regeneration fades to zero"/>
    <Float64 name="time_constant" valueReference="6" causality="parameter" variability="fixed" initial="exact" unit="s" min="0.0" max="1.0" start="0.01" description="first-order torque response"/>
    <Float64 name="efficiency" valueReference="7" causality="parameter" variability="fixed" initial="exact" unit="1" min="1e-09" max="1.0" start="0.92" description="motor and inverter efficiency, both ways"/>
    <Float64 name="throttle" valueReference="8" causality="input" variability="continuous" unit="%" start="0.0" description="accelerator pedal, 0..100 %"/>
    <Float64 name="brake" valueReference="9" causality="input" variability="continuous" unit="%" start="0.0" description="brake pedal, 0..100 % (regeneration)"/>
    <Float64 name="engine_speed" valueReference="10" causality="input" variability="continuous" unit="rpm" start="0.0" description="speed of the output shaft"/>
    <Float64 name="output_torque" valueReference="11" causality="output" variability="continuous" initial="exact" unit="kN.m" start="0.0" description="torque the powertrain puts on the shaft"/>
    <Float64 name="torque_demand" valueReference="12" causality="output" variability="continuous" initial="exact" unit="N.m" start="0.0" description="torque demanded from the pedals"/>
    <Float64 name="power_electric" valueReference="13" causality="output" variability="continuous" initial="exact" unit="W" start="0.0" description="electrical power, &gt; 0 drawn from the battery"/>
    <Float64 name="energy_drive" valueReference="14" causality="output" variability="continuous" initial="exact" unit="J" start="0.0" description="electrical energy drawn for driving"/>
    <Float64 name="energy_regen" valueReference="15" causality="output" variability="continuous" initial="exact" unit="J" start="0.0" description="electrical energy regenerated"/>
    <Boolean name="regen" valueReference="16" causality="parameter" variability="fixed" initial="exact" start="true" description="regenerate on the brake pedal"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="11"/>
    <Output valueReference="12"/>
    <Output valueReference="13"/>
    <Output valueReference="14"/>
    <Output valueReference="15"/>
  </ModelStructure>
</fmiModelDescription>
