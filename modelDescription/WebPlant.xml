<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="WebPlant" guid="{cfc324db-31f8-71cb-a0f1-dc955a6129ac}" description="Direct unwind/rewind web transport (Lin 2003, eqs. 1-8, 29-32): web tension, roll speeds and angles, stick-slip friction, roll radius and inertia, unwind eccentricity" author="webtension developers" version="0.1.0" copyright="MIT OR Apache-2.0" license="MIT OR Apache-2.0" generationTool="webtension 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="WebPlant" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/><DisplayUnit name="kgf" factor="0.10197162129779283"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/V"><BaseUnit s="1" A="1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Initialization, state changes of the model (e.g. stick/slip, slack web)"/>
    <Category name="logStatusWarning" description="Calls that returned fmi2Warning"/>
    <Category name="logStatusError" description="Calls that returned fmi2Error, with the reason"/>
    <Category name="logStatusFatal" description="Calls that returned fmi2Fatal"/>
    <Category name="logAll" description="Every call"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="u_u" valueReference="0" description="Unwind drive voltage (torque command; positive brakes the web)" causality="input" variability="continuous">
      <Real unit="V" start="1.7500000000000002"/>
    </ScalarVariable>
    <ScalarVariable name="u_r" valueReference="1" description="Rewind drive voltage (positive winds the web on)" causality="input" variability="continuous">
      <Real unit="V" start="0.625"/>
    </ScalarVariable>
    <ScalarVariable name="omega_u" valueReference="2" description="Unwind roll speed (encoder)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="omega_r" valueReference="3" description="Rewind roll speed (encoder)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="theta_u" valueReference="4" description="Unwind roll angle since start (encoder)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="theta_r" valueReference="5" description="Rewind roll angle since start (encoder)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="tension" valueReference="6" description="Web tension at the load cell" causality="output" variability="continuous" initial="calculated">
      <Real unit="N" displayUnit="kgf" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="v_u" valueReference="7" description="Surface speed of the unwind roll" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="v_r" valueReference="8" description="Surface speed of the rewind roll" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="R_u" valueReference="9" description="True unwind roll radius" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="R_r" valueReference="10" description="True rewind roll radius" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tension_0" valueReference="11" description="Initial web tension, rolls at rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" displayUnit="kgf" min="0" start="4.903325"/>
    </ScalarVariable>
    <ScalarVariable name="L" valueReference="12" description="Total free web length between the rolls" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="K" valueReference="13" description="Web spring constant (K L = E A)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="9468.5"/>
    </ScalarVariable>
    <ScalarVariable name="R_u0" valueReference="14" description="Initial unwind roll radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.035"/>
    </ScalarVariable>
    <ScalarVariable name="R_r0" valueReference="15" description="Initial rewind roll radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.0125"/>
    </ScalarVariable>
    <ScalarVariable name="R_core" valueReference="16" description="Core radius of both rolls" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.0125"/>
    </ScalarVariable>
    <ScalarVariable name="h" valueReference="17" description="Web thickness" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="4e-5"/>
    </ScalarVariable>
    <ScalarVariable name="rho" valueReference="18" description="Web density (roll inertia only)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" min="0" start="1390"/>
    </ScalarVariable>
    <ScalarVariable name="w" valueReference="19" description="Web width (roll inertia only)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.017753437499999997"/>
    </ScalarVariable>
    <ScalarVariable name="J_fix_u" valueReference="20" description="Unwind motor + hub inertia (without web)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="0.0006782764181513111"/>
    </ScalarVariable>
    <ScalarVariable name="J_fix_r" valueReference="21" description="Rewind motor + hub inertia (without web)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="0.0006782764181513111"/>
    </ScalarVariable>
    <ScalarVariable name="b_u" valueReference="22" description="Unwind bearing (viscous) friction coefficient" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0.0004903325"/>
    </ScalarVariable>
    <ScalarVariable name="b_r" valueReference="23" description="Rewind bearing (viscous) friction coefficient" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0.0004903325"/>
    </ScalarVariable>
    <ScalarVariable name="C_u" valueReference="24" description="Unwind Coulomb friction torque" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" min="0" start="0.034323275"/>
    </ScalarVariable>
    <ScalarVariable name="C_r" valueReference="25" description="Rewind Coulomb friction torque" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" min="0" start="0.034323275"/>
    </ScalarVariable>
    <ScalarVariable name="C_su" valueReference="26" description="Unwind static (breakaway) friction torque, &gt;= C_u" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" min="0" start="0.034323275"/>
    </ScalarVariable>
    <ScalarVariable name="C_sr" valueReference="27" description="Rewind static (breakaway) friction torque, &gt;= C_r" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" min="0" start="0.034323275"/>
    </ScalarVariable>
    <ScalarVariable name="K_u" valueReference="28" description="Unwind motor torque constant" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m/V" min="0" start="0.0980665"/>
    </ScalarVariable>
    <ScalarVariable name="K_r" valueReference="29" description="Rewind motor torque constant" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m/V" min="0" start="0.0980665"/>
    </ScalarVariable>
    <ScalarVariable name="W_u" valueReference="30" description="Weight of the unwind roll (eccentricity torque)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" start="0.8125384696817294"/>
    </ScalarVariable>
    <ScalarVariable name="e_u" valueReference="31" description="Eccentricity of the unwind roll" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="phi_u" valueReference="32" description="Initial angle of the eccentricity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_eps" valueReference="33" description="Karnopp stick window: |omega| below it counts as at rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" start="0.0001"/>
    </ScalarVariable>
    <ScalarVariable name="max_step" valueReference="34" description="Largest internal RK4 sub-step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-7" start="0.00025"/>
    </ScalarVariable>
    <ScalarVariable name="tau_lc" valueReference="35" description="Load-cell first-order lag time constant (0: ideal load cell)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="noise_lc" valueReference="36" description="Load-cell noise: standard deviation of white Gaussian noise added to tension, one draw per communication step (0: off)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="noise_seed" valueReference="37" description="Seed of the load-cell noise (same seed, same noise)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2147483647" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="web_attached" valueReference="38" description="false detaches the web: rolls run alone (friction identification)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="" dependenciesKind=""/>
      <Unknown index="4" dependencies="" dependenciesKind=""/>
      <Unknown index="5" dependencies="" dependenciesKind=""/>
      <Unknown index="6" dependencies="" dependenciesKind=""/>
      <Unknown index="7" dependencies="" dependenciesKind=""/>
      <Unknown index="8" dependencies="" dependenciesKind=""/>
      <Unknown index="9" dependencies="" dependenciesKind=""/>
      <Unknown index="10" dependencies="" dependenciesKind=""/>
      <Unknown index="11" dependencies="" dependenciesKind=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="" dependenciesKind=""/>
      <Unknown index="4" dependencies="" dependenciesKind=""/>
      <Unknown index="5" dependencies="" dependenciesKind=""/>
      <Unknown index="6" dependencies="" dependenciesKind=""/>
      <Unknown index="7" dependencies="12 39" dependenciesKind="dependent dependent"/>
      <Unknown index="8" dependencies="" dependenciesKind=""/>
      <Unknown index="9" dependencies="" dependenciesKind=""/>
      <Unknown index="10" dependencies="15" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies="16 17" dependenciesKind="dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
