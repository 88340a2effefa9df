<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Sampler" guid="{6d1c2a0e-7e4b-4c55-9d0a-sampler00001}"
  description="Reports its own steps, for multi-rate checks" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="sampler" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="sampled input">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="h" valueReference="1" causality="output" variability="discrete" initial="exact" description="size of the last step">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="t_start" valueReference="2" causality="output" variability="discrete" initial="exact" description="start of the last step">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="u_seen" valueReference="3" causality="output" variability="discrete" initial="exact" description="u at the start of the last step">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="time" valueReference="4" causality="output" variability="continuous" initial="calculated" description="the FMU's time">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete" initial="exact" description="doStep calls so far">
      <Integer start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
