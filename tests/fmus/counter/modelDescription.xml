<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Counter" guid="{6d1c2a0e-7e4b-4c55-9d0a-counter00001}"
  description="Integer counter with a Boolean parity output" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="increment" valueReference="0" causality="input" variability="discrete" description="added per step">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="enable" valueReference="0" causality="input" variability="discrete" description="count while true">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="count" valueReference="1" causality="output" variability="discrete" initial="calculated" description="the count">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="odd" valueReference="1" causality="output" variability="discrete" initial="calculated" description="count is odd">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="start_count" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="initial count">
      <Integer start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="5"/>
      <Unknown index="4" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
