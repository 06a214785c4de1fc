<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Remus100"
  guid="{5c1f4a7e-2b9d-4e61-9a3f-7d0e8b6c2a41}"
  description="REMUS 100 AUV: Fossen's 6-DOF model with fin and propeller dynamics and an onboard speed, yaw-rate and depth autopilot"
  generationTool="auvform fmus (hand-written C99)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Remus100"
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
    <Unit name="rpm">
      <BaseUnit s="-1" factor="0.016666666666666666"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2"/>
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
        description="Roll angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="theta" valueReference="4" causality="output" variability="continuous"
        description="Pitch angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="psi" valueReference="5" causality="output" variability="continuous"
        description="Yaw angle from north, clockwise positive, wrapped to (-pi, pi]">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="u" valueReference="6" causality="output" variability="continuous"
        description="Surge velocity (body, over ground)">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="v" valueReference="7" causality="output" variability="continuous"
        description="Sway velocity (body, over ground)">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="w" valueReference="8" causality="output" variability="continuous"
        description="Heave velocity (body, over ground)">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="p" valueReference="9" causality="output" variability="continuous"
        description="Roll rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="q" valueReference="10" causality="output" variability="continuous"
        description="Pitch rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="r" valueReference="11" causality="output" variability="continuous"
        description="Yaw rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="rudder" valueReference="12" causality="output" variability="continuous"
        description="Actual rudder angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="stern" valueReference="13" causality="output" variability="continuous"
        description="Actual stern-plane angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="rpm" valueReference="14" causality="output" variability="continuous"
        description="Actual propeller speed">
      <Real unit="rpm"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="rudder_cmd" valueReference="15" causality="input" variability="continuous"
        description="Rudder command (control_mode 0), saturated to +-fin_max">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="stern_cmd" valueReference="16" causality="input" variability="continuous"
        description="Stern-plane command (control_mode 0), saturated to +-fin_max">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="rpm_cmd" valueReference="17" causality="input" variability="continuous"
        description="Propeller command (control_mode 0), saturated to [0, rpm_max]">
      <Real unit="rpm" start="0.0"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="u_ref" valueReference="18" causality="input" variability="continuous"
        description="Surge speed reference (control_mode 1), negative values act as 0">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="r_ref" valueReference="19" causality="input" variability="continuous"
        description="Yaw rate reference (control_mode 1), capped to min(r_max, u_r / turn_radius_min)">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="z_ref" valueReference="20" causality="input" variability="continuous"
        description="Depth reference, positive down (control_mode 1)">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="x0" valueReference="21" causality="parameter" variability="fixed"
        description="Initial north position">
      <Real unit="m" min="-10000000.0" max="10000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="y0" valueReference="22" causality="parameter" variability="fixed"
        description="Initial east position">
      <Real unit="m" min="-10000000.0" max="10000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="z0" valueReference="23" causality="parameter" variability="fixed"
        description="Initial depth">
      <Real unit="m" min="0.0" max="6000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="psi0" valueReference="24" causality="parameter" variability="fixed"
        description="Initial heading">
      <Real unit="rad" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="u0" valueReference="25" causality="parameter" variability="fixed"
        description="Initial surge speed; the propeller starts at the matching trim rpm">
      <Real unit="m/s" min="0.0" max="3.0" start="0.0"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="current_speed" valueReference="26" causality="parameter" variability="tunable"
        description="Ocean current speed (horizontal, constant in NED)">
      <Real unit="m/s" min="0.0" max="3.0" start="0.0"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="current_direction" valueReference="27" causality="parameter" variability="tunable"
        description="Direction the current flows towards, from north">
      <Real unit="rad" min="-6.283185307179586" max="6.283185307179586" start="0.0"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="h_internal" valueReference="28" causality="parameter" variability="fixed"
        description="Internal RK4 step; doStep sub-steps any communication step">
      <Real unit="s" min="0.0001" max="0.05" start="0.02"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="speed_kp" valueReference="29" causality="parameter" variability="tunable"
        description="Speed loop proportional gain (rpm per m/s)">
      <Real min="0.0" max="100000.0" start="400.0"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="speed_ki" valueReference="30" causality="parameter" variability="tunable"
        description="Speed loop integral gain (rpm per m)">
      <Real min="0.0" max="100000.0" start="100.0"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="speed_tau" valueReference="31" causality="parameter" variability="tunable"
        description="Time constant of the speed reference model the speed PI tracks">
      <Real unit="s" min="0.1" max="100.0" start="2.0"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="yaw_kp" valueReference="32" causality="parameter" variability="tunable"
        description="Yaw-rate loop proportional gain (rad rudder per rad/s)">
      <Real min="0.0" max="1000.0" start="5.0"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="yaw_ki" valueReference="33" causality="parameter" variability="tunable"
        description="Yaw-rate loop integral gain (rad rudder per rad)">
      <Real min="0.0" max="1000.0" start="3.0"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="depth_kp" valueReference="34" causality="parameter" variability="tunable"
        description="Depth loop proportional gain (rad pitch per m)">
      <Real min="0.0" max="10.0" start="0.2"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="depth_ki" valueReference="35" causality="parameter" variability="tunable"
        description="Depth loop integral gain (rad pitch per m s)">
      <Real min="0.0" max="10.0" start="0.001"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="pitch_kp" valueReference="36" causality="parameter" variability="tunable"
        description="Pitch loop proportional gain (rad stern per rad)">
      <Real min="0.0" max="1000.0" start="5.0"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="pitch_ki" valueReference="37" causality="parameter" variability="tunable"
        description="Pitch loop integral gain (rad stern per rad s)">
      <Real min="0.0" max="1000.0" start="0.3"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="pitch_kd" valueReference="38" causality="parameter" variability="tunable"
        description="Pitch loop derivative gain on the pitch rate (rad stern per rad/s)">
      <Real min="0.0" max="1000.0" start="2.0"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="theta_max" valueReference="39" causality="parameter" variability="tunable"
        description="Largest pitch reference of the depth loop">
      <Real unit="rad" min="0.01" max="1.2" start="0.3"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="r_max" valueReference="40" causality="parameter" variability="tunable"
        description="Largest yaw-rate reference the autopilot accepts">
      <Real unit="rad/s" min="0.0" max="1.0" start="0.08726646259971647"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="turn_radius_min" valueReference="41" causality="parameter" variability="tunable"
        description="Tightest turn the autopilot requests: |r_ref| &lt;= u_r / turn_radius_min">
      <Real unit="m" min="1.0" max="1000.0" start="22.0"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="length" valueReference="42" causality="parameter" variability="fixed"
        description="Hull length">
      <Real unit="m" min="0.3" max="20.0" start="1.6"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="diameter" valueReference="43" causality="parameter" variability="fixed"
        description="Hull diameter">
      <Real unit="m" min="0.02" max="2.0" start="0.19"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="rho" valueReference="44" causality="parameter" variability="fixed"
        description="Water density">
      <Real unit="kg/m3" min="900.0" max="1100.0" start="1026.0"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="z_g" valueReference="45" causality="parameter" variability="fixed"
        description="Centre of gravity below the body origin (metacentric height)">
      <Real unit="m" min="0.001" max="0.5" start="0.02"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="Cd_hull" valueReference="46" causality="parameter" variability="fixed"
        description="Hull drag coefficient on the frontal area (Allen et al. 2000)">
      <Real min="0.0" max="2.0" start="0.42"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="Cd_crossflow" valueReference="47" causality="parameter" variability="fixed"
        description="2-D cross-flow drag coefficient of a circular section (Hoerner)">
      <Real min="0.0" max="5.0" start="1.1977"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="fin_area" valueReference="48" causality="parameter" variability="fixed"
        description="Area of one fin">
      <Real unit="m2" min="0.0" max="1.0" start="0.00665"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="CL_rudder" valueReference="49" causality="parameter" variability="fixed"
        description="Rudder lift coefficient">
      <Real min="0.0" max="5.0" start="0.5"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="CL_stern" valueReference="50" causality="parameter" variability="fixed"
        description="Stern-plane lift coefficient">
      <Real min="0.0" max="5.0" start="0.7"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="fin_max" valueReference="51" causality="parameter" variability="fixed"
        description="Fin deflection limit">
      <Real unit="rad" min="0.0" max="0.7" start="0.2617993877991494"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="T_fin" valueReference="52" causality="parameter" variability="fixed"
        description="Fin actuator time constant">
      <Real unit="s" min="0.01" max="10.0" start="0.1"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="rpm_max" valueReference="53" causality="parameter" variability="fixed"
        description="Propeller speed limit">
      <Real unit="rpm" min="1.0" max="10000.0" start="1525.0"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="T_prop" valueReference="54" causality="parameter" variability="fixed"
        description="Propeller time constant">
      <Real unit="s" min="0.01" max="100.0" start="1.0"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="prop_diameter" valueReference="55" causality="parameter" variability="fixed"
        description="Propeller diameter">
      <Real unit="m" min="0.01" max="2.0" start="0.14"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="thrust_deduction" valueReference="56" causality="parameter" variability="fixed"
        description="Thrust deduction number">
      <Real min="0.0" max="0.9" start="0.1"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="T_surge" valueReference="57" causality="parameter" variability="fixed"
        description="Low-speed surge damping time constant">
      <Real unit="s" min="0.1" max="10000.0" start="20.0"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="T_sway" valueReference="58" causality="parameter" variability="fixed"
        description="Low-speed sway damping time constant">
      <Real unit="s" min="0.1" max="10000.0" start="20.0"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="T_heave" valueReference="59" causality="parameter" variability="fixed"
        description="Heave damping time constant">
      <Real unit="s" min="0.1" max="10000.0" start="20.0"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="T_yaw" valueReference="60" causality="parameter" variability="fixed"
        description="Yaw damping time constant">
      <Real unit="s" min="0.01" max="10000.0" start="1.0"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="zeta_roll" valueReference="61" causality="parameter" variability="fixed"
        description="Relative damping ratio in roll">
      <Real min="0.0" max="5.0" start="0.3"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="zeta_pitch" valueReference="62" causality="parameter" variability="fixed"
        description="Relative damping ratio in pitch">
      <Real min="0.0" max="5.0" start="0.8"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="r44" valueReference="63" causality="parameter" variability="fixed"
        description="Added roll inertia as a fraction of the roll inertia">
      <Real min="0.0" max="5.0" start="0.3"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="mass" valueReference="64" causality="calculatedParameter" variability="fixed" initial="calculated"
        description="Vehicle mass (neutrally buoyant spheroid)">
      <Real unit="kg"/>
    </ScalarVariable>
    <!-- 66 -->
    <ScalarVariable name="plan_u_min" valueReference="65" causality="parameter" variability="tunable"
        description="Lowest surge speed a trajectory planner requests (the speed loop holds it without stalling the propeller)">
      <Real unit="m/s" min="0.0" max="3.0" start="0.5"/>
    </ScalarVariable>
    <!-- 67 -->
    <ScalarVariable name="plan_u_max" valueReference="66" causality="parameter" variability="tunable"
        description="Highest surge speed a trajectory planner requests (below the propeller's rpm_max)">
      <Real unit="m/s" min="0.0" max="3.0" start="2.4"/>
    </ScalarVariable>
    <!-- 68 -->
    <ScalarVariable name="plan_u_cruise" valueReference="67" causality="parameter" variability="tunable"
        description="Surge speed a trajectory planner requests when it has nothing better to go by">
      <Real unit="m/s" min="0.0" max="3.0" start="1.5"/>
    </ScalarVariable>
    <!-- 69 -->
    <ScalarVariable name="plan_r_max" valueReference="68" causality="parameter" variability="tunable"
        description="Largest yaw rate a trajectory planner requests (the autopilot caps at min(r_max, u_r / turn_radius_min))">
      <Real unit="rad/s" min="0.0" max="1.0" start="0.09"/>
    </ScalarVariable>
    <!-- 70 -->
    <ScalarVariable name="control_mode" valueReference="69" causality="parameter" variability="fixed"
        description="0 = actuator inputs, 1 = onboard autopilot (u_ref, r_ref, z_ref)">
      <Integer min="0" max="1" start="1"/>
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
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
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
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="65"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
