<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Failer" guid="{6d1c2a0e-7e4b-4c55-9d0a-failer000001}"
  description="Returns fmi2Error in the step that would pass t_fail" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="failer" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="output" variability="continuous" initial="calculated" description="the FMU's time">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="t_fail" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="failure time">
      <Real start="0.5"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
