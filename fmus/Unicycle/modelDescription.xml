<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Unicycle"
  guid="{5b1f7c3e-2a90-4d6b-9e48-7c0a3d12f5b9}"
  description="Idealised vehicle of the paper: planar unicycle kinematics with first-order, limited surge speed, yaw rate and depth responses"
  generationTool="auvform fmus (hand-written C99)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Unicycle"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="false">
    <SourceFiles>
      <File name="fmi2_glue.c"/>
      <File name="model_core.c"/>
      <File name="model.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: rejected values, wrong calls, failed steps"/>
    <Category name="logStatusWarning"/>
    <Category name="logAll"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="60" stepSize="0.1"/>

  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
        description="North position (NED)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"
        description="East position (NED)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="z" valueReference="2" causality="output" variability="continuous"
        description="Depth, positive down (NED)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="phi" valueReference="3" causality="output" variability="continuous"
        description="Roll angle (always 0)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="theta" valueReference="4" causality="output" variability="continuous"
        description="Pitch angle (always 0)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="psi" valueReference="5" causality="output" variability="continuous"
        description="Yaw angle from north, clockwise positive, wrapped to (-pi, pi]">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="u" valueReference="6" causality="output" variability="continuous"
        description="Surge speed">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="v" valueReference="7" causality="output" variability="continuous"
        description="Sway velocity (always 0)">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="w" valueReference="8" causality="output" variability="continuous"
        description="Heave velocity (= dz/dt)">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="p" valueReference="9" causality="output" variability="continuous"
        description="Roll rate (always 0)">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="q" valueReference="10" causality="output" variability="continuous"
        description="Pitch rate (always 0)">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="r" valueReference="11" causality="output" variability="continuous"
        description="Yaw rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="u_ref" valueReference="12" causality="input" variability="continuous"
        description="Surge speed reference, saturated to [u_min, u_max]">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="r_ref" valueReference="13" causality="input" variability="continuous"
        description="Yaw rate reference, saturated to +-r_max">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="z_ref" valueReference="14" causality="input" variability="continuous"
        description="Depth reference, positive down">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="x0" valueReference="15" causality="parameter" variability="fixed"
        description="Initial north position">
      <Real unit="m" min="-10000000.0" max="10000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="y0" valueReference="16" causality="parameter" variability="fixed"
        description="Initial east position">
      <Real unit="m" min="-10000000.0" max="10000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="z0" valueReference="17" causality="parameter" variability="fixed"
        description="Initial depth">
      <Real unit="m" min="0.0" max="6000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="psi0" valueReference="18" causality="parameter" variability="fixed"
        description="Initial heading">
      <Real unit="rad" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="u0" valueReference="19" causality="parameter" variability="fixed"
        description="Initial surge speed, within [u_min, u_max]">
      <Real unit="m/s" min="-10.0" max="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="tau_u" valueReference="20" causality="parameter" variability="fixed"
        description="Time constant of the surge speed response">
      <Real unit="s" min="0.001" max="100.0" start="0.2"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="tau_r" valueReference="21" causality="parameter" variability="fixed"
        description="Time constant of the yaw rate response">
      <Real unit="s" min="0.001" max="100.0" start="0.1"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="tau_z" valueReference="22" causality="parameter" variability="fixed"
        description="Time constant of the depth response">
      <Real unit="s" min="0.001" max="1000.0" start="1.0"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="u_min" valueReference="23" causality="parameter" variability="fixed"
        description="Lowest surge speed">
      <Real unit="m/s" min="-10.0" max="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="u_max" valueReference="24" causality="parameter" variability="fixed"
        description="Highest surge speed">
      <Real unit="m/s" min="-10.0" max="10.0" start="3.0"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="r_max" valueReference="25" causality="parameter" variability="fixed"
        description="Largest yaw rate magnitude">
      <Real unit="rad/s" min="0.0" max="10.0" start="1.0"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="w_max" valueReference="26" causality="parameter" variability="fixed"
        description="Largest heave speed magnitude">
      <Real unit="m/s" min="0.0" max="10.0" start="0.5"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="h_internal" valueReference="27" causality="parameter" variability="fixed"
        description="Internal RK4 step; doStep sub-steps any communication step">
      <Real unit="s" min="0.0001" max="0.1" start="0.01"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="current_north" valueReference="28" causality="input" variability="continuous"
        description="North component of the water's velocity over ground (ocean current), held over a step">
      <Real unit="m/s" min="-5.0" max="5.0" start="0.0"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="current_east" valueReference="29" causality="input" variability="continuous"
        description="East component of the water's velocity over ground (ocean current), held over a step">
      <Real unit="m/s" min="-5.0" max="5.0" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies="15"/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
