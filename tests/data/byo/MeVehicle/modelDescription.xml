<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="MeVehicle" guid="{6f0b3c1e-9a47-4d2b-8e15-3c7a2f9d1b04}"
  description="Kinematic AUV as a model exchange FMU (tests)" generationTool="auvform tests (hand-written C99)"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="MeVehicle" completedIntegratorStepNotNeeded="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="z" valueReference="2" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="psi" valueReference="3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="4" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="u_ref" valueReference="5" causality="input" variability="continuous">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="r_ref" valueReference="6" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="z_ref" valueReference="7" causality="input" variability="continuous">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="8" causality="parameter" variability="fixed">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="y0" valueReference="9" causality="parameter" variability="fixed">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="z0" valueReference="10" causality="parameter" variability="fixed">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="psi0" valueReference="11" causality="parameter" variability="fixed">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u0" valueReference="12" causality="parameter" variability="fixed">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="tau_u" valueReference="13" causality="parameter" variability="fixed">
      <Real unit="s" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="tau_z" valueReference="14" causality="parameter" variability="fixed">
      <Real unit="s" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="r_max" valueReference="15" causality="parameter" variability="fixed">
      <Real unit="rad/s" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="16" causality="local" variability="continuous">
      <Real unit="m/s" derivative="1"/>
    </ScalarVariable>
    <ScalarVariable name="der(y)" valueReference="17" causality="local" variability="continuous">
      <Real unit="m/s" derivative="2"/>
    </ScalarVariable>
    <ScalarVariable name="der(z)" valueReference="18" causality="local" variability="continuous">
      <Real unit="m/s" derivative="3"/>
    </ScalarVariable>
    <ScalarVariable name="der(psi)" valueReference="19" causality="local" variability="continuous">
      <Real unit="rad/s" derivative="4"/>
    </ScalarVariable>
    <ScalarVariable name="der(u)" valueReference="20" causality="local" variability="continuous">
      <Real unit="m/s2" derivative="5"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="17" dependencies="4 5"/>
      <Unknown index="18" dependencies="4 5"/>
      <Unknown index="19" dependencies="3 8"/>
      <Unknown index="20" dependencies="7"/>
      <Unknown index="21" dependencies="5 6"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
