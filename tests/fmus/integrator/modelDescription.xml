<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Integrator" guid="{6d1c2a0e-7e4b-4c55-9d0a-integrator01}"
  description="x(t+h) = x(t) + h*u(t), explicit Euler" generationTool="OtherTool 1.0 (hand-written test FMU)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="integrator" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="derivative of x">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="state">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="initial state">
      <Real start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
