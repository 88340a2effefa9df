<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Toggle" guid="{6d1c2a0e-7e4b-4c55-9d0a-toggle000001}"
  description="out = not in, twice = 2*n (direct feedthrough)" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="toggle" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="in" valueReference="0" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="out" valueReference="1" causality="output" variability="discrete" initial="calculated" description="not in">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="input" variability="discrete">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="twice" valueReference="1" causality="output" variability="discrete" initial="calculated" description="2*n">
      <Integer/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="4" dependencies="3"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="4" dependencies="3"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
