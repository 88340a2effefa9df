<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Gain" guid="{6d1c2a0e-7e4b-4c55-9d0a-gain00000001}"
  description="y = k*u + b (direct feedthrough)" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="gain" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="false"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="k*u + b">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="gain">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="b" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="offset">
      <Real start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 3 4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
