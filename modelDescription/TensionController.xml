<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TensionController" guid="{55a0fe99-657f-e47a-3546-e64ef0144991}" description="Observer-based web tension controller with Coulomb friction, bearing friction and inertia compensation (Lin 2003), digital at sample_period" author="webtension developers" version="0.1.0" copyright="MIT OR Apache-2.0" license="MIT OR Apache-2.0" generationTool="webtension 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="TensionController" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/><DisplayUnit name="kgf" factor="0.10197162129779283"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m/V"><BaseUnit s="1" A="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="V.s/rad"><BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/></Unit>
    <Unit name="V/(N.s)"><BaseUnit m="1" s="-2" A="-1"/></Unit>
    <Unit name="V/N"><BaseUnit m="1" s="-1" A="-1"/></Unit>
    <Unit name="V/rad"><BaseUnit kg="1" m="2" s="-3" A="-1" rad="-1"/></Unit>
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
    <ScalarVariable name="omega_u" valueReference="0" description="Measured unwind roll speed" causality="input" variability="continuous">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_r" valueReference="1" description="Measured rewind roll speed" causality="input" variability="continuous">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="theta_u" valueReference="2" description="Measured unwind roll angle (online radius)" causality="input" variability="continuous">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="theta_r" valueReference="3" description="Measured rewind roll angle (online radius)" causality="input" variability="continuous">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tension_meas" valueReference="4" description="Load-cell tension: feedback with feedback=3; its initial value sets the rewind's holding torque" causality="input" variability="continuous">
      <Real unit="N" displayUnit="kgf" start="4.903325"/>
    </ScalarVariable>
    <ScalarVariable name="tension_ref" valueReference="5" description="Tension set point" causality="input" variability="continuous">
      <Real unit="N" displayUnit="kgf" start="4.903325"/>
    </ScalarVariable>
    <ScalarVariable name="u_u" valueReference="6" description="Unwind drive voltage (positive brakes the web)" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="u_r" valueReference="7" description="Rewind drive voltage" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="tension_est" valueReference="8" description="Observer's tension estimate (Song's formula with feedback=2)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N" displayUnit="kgf"/>
    </ScalarVariable>
    <ScalarVariable name="R_u_est" valueReference="9" description="Online unwind radius estimate (29)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="R_r_est" valueReference="10" description="Online rewind radius estimate (30)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v_ref" valueReference="11" description="Surface speed reference: the start-up profile's, or speed_ref" causality="output" variability="discrete" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="J_u_est" valueReference="12" description="Online unwind inertia estimate J(R_u_est)" causality="output" variability="discrete" initial="calculated">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <ScalarVariable name="b_est" valueReference="13" description="Bearing friction the observer uses: b_hat, or its online estimate (friction_adaptation)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m.s/rad"/>
    </ScalarVariable>
    <ScalarVariable name="C_est" valueReference="14" description="Coulomb friction the observer uses: C_hat, or its online estimate (friction_adaptation)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="feedback" valueReference="15" description="Tension feedback: 1 PI observer (Figs. 2-4), 2 Song's formula, 3 load cell (Fig. 5)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="inertia_compensation" valueReference="16" description="gamma of the PI observer: add the filtered inertia torque to the estimate" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="b_hat" valueReference="17" description="Bearing friction coefficient used by the observer" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0.0004903325"/>
    </ScalarVariable>
    <ScalarVariable name="C_hat" valueReference="18" description="Coulomb friction torque used by the observer" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" min="0" start="0.034323275"/>
    </ScalarVariable>
    <ScalarVariable name="sample_period" valueReference="19" description="Controller sample time T_s" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="K_pt" valueReference="20" description="Tension PI proportional gain" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/N" min="0" start="0.04413"/>
    </ScalarVariable>
    <ScalarVariable name="K_it" valueReference="21" description="Tension PI integral gain" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/(N.s)" min="0" start="0.5019"/>
    </ScalarVariable>
    <ScalarVariable name="K_ps" valueReference="22" description="Speed PI proportional gain" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V.s/rad" min="0" start="0.3686"/>
    </ScalarVariable>
    <ScalarVariable name="K_is" valueReference="23" description="Speed PI integral gain" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V/rad" min="0" start="2.58"/>
    </ScalarVariable>
    <ScalarVariable name="K_po" valueReference="24" description="Observer proportional gain (2 J/tau_o)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0.00980665"/>
    </ScalarVariable>
    <ScalarVariable name="K_io" valueReference="25" description="Observer integral gain (J/(zeta tau_o)^2)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m/rad" min="0" start="0.032688833333333334"/>
    </ScalarVariable>
    <ScalarVariable name="T_f" valueReference="26" description="Filtered inertia block time constant (tau_o/a)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0" start="0.015"/>
    </ScalarVariable>
    <ScalarVariable name="omega_f" valueReference="27" description="Song's filter natural frequency" causality="parameter" variability="tunable" initial="exact">
      <Real unit="rad/s" min="0" start="66.7"/>
    </ScalarVariable>
    <ScalarVariable name="zeta_f" valueReference="28" description="Song's filter damping ratio" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="R_u0" valueReference="29" description="Controller's initial unwind radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.035"/>
    </ScalarVariable>
    <ScalarVariable name="R_r0" valueReference="30" description="Controller's initial rewind radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.0125"/>
    </ScalarVariable>
    <ScalarVariable name="h" valueReference="31" description="Controller's web thickness" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="4e-5"/>
    </ScalarVariable>
    <ScalarVariable name="R_core" valueReference="32" description="Controller's core radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.0125"/>
    </ScalarVariable>
    <ScalarVariable name="J_fix_u" valueReference="33" description="Controller's unwind motor + hub inertia" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="0.0006782774253916668"/>
    </ScalarVariable>
    <ScalarVariable name="rho" valueReference="34" description="Controller's web density" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" min="0" start="1390"/>
    </ScalarVariable>
    <ScalarVariable name="w" valueReference="35" description="Controller's web width" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.017753125"/>
    </ScalarVariable>
    <ScalarVariable name="K_u" valueReference="36" description="Controller's unwind torque constant" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/V" min="0" start="0.0980665"/>
    </ScalarVariable>
    <ScalarVariable name="K_r" valueReference="37" description="Controller's rewind torque constant" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/V" min="0" start="0.0980665"/>
    </ScalarVariable>
    <ScalarVariable name="u_max" valueReference="38" description="Drive voltage limit (both drives, anti-windup)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" min="0" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="t_hold" valueReference="39" description="Speed profile: time at rest before the ramp" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="accel" valueReference="40" description="Speed profile: surface acceleration of the ramp" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m/s2" min="0" start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="v_final" valueReference="41" description="Speed profile: final surface speed" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m/s" min="0" start="3.5"/>
    </ScalarVariable>
    <ScalarVariable name="friction_adaptation" valueReference="42" description="Case 5: identify b and C online (no load cell) and use the estimates in the observer, starting from b_hat, C_hat" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="J_fix_r" valueReference="43" description="Controller's rewind motor + hub inertia (friction adaptation only)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" start="0.0006782774253916668"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_tau" valueReference="44" description="Friction adaptation: regressor filter time constant" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_sigma" valueReference="45" description="Friction adaptation: standard deviation of the regression's equation error" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" start="0.0008"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_drift_b" valueReference="46" description="Friction adaptation: drift of b per square root of a second" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="5e-6"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_drift_C" valueReference="47" description="Friction adaptation: drift of C per square root of a second" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" start="0.0027"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_sd_b0" valueReference="48" description="Friction adaptation: prior standard deviation of b about b_hat" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" start="0.000980665"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_sd_C0" valueReference="49" description="Friction adaptation: prior standard deviation of C about C_hat" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" start="0.06864655"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_omega_min" valueReference="50" description="Friction adaptation: a roll slides (and its data count) above this speed" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="adapt_excitation" valueReference="51" description="Friction adaptation: b and C are separated while the speed regressor changes by this fraction within 50 adapt_tau" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" start="0.07"/>
    </ScalarVariable>
    <ScalarVariable name="speed_ref_external" valueReference="52" description="Speed reference from the input speed_ref (the line's speed master) instead of the start-up profile t_hold, accel, v_final" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="speed_ref" valueReference="53" description="The line's surface-speed reference, used with speed_ref_external (else ignored)" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="7" dependencies="1 3 5 6" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="8" dependencies="2 4 54" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="9" dependencies="1 3" dependenciesKind="dependent dependent"/>
      <Unknown index="10" dependencies="3" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies="4" dependenciesKind="dependent"/>
      <Unknown index="12" dependencies="54" dependenciesKind="dependent"/>
      <Unknown index="13" dependencies="3" dependenciesKind="dependent"/>
      <Unknown index="14" dependencies="" dependenciesKind=""/>
      <Unknown index="15" dependencies="" dependenciesKind=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
