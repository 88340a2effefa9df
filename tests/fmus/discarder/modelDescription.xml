<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Discarder" guid="{6d1c2a0e-7e4b-4c55-9d0a-discarder001}"
  description="Discards partway through the step that crosses t_discard" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="discarder" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="output" variability="continuous" initial="calculated" description="the FMU's time">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="t_discard" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="where the step is cut">
      <Real start="0.25"/>
    </ScalarVariable>
    <ScalarVariable name="discards" valueReference="0" causality="output" variability="discrete" initial="exact" description="discarded steps so far">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="stall" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="make no progress at t_discard">
      <Boolean start="false"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
