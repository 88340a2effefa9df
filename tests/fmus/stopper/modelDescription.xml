<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Stopper" guid="{6d1c2a0e-7e4b-4c55-9d0a-stopper00001}"
  description="Ends the simulation at t_stop (fmi2Discard + fmi2Terminated)" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="stopper" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="output" variability="continuous" initial="calculated" description="the FMU's time">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="t_stop" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="end of the experiment">
      <Real start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="steps" valueReference="0" causality="output" variability="discrete" initial="exact" description="completed steps">
      <Integer start="0"/>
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
