<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="HandForceController" guid="{998a465d-577a-4c26-aa09-3706cfddd99c}" description="The anaesthetist's hand during laryngoscopy: a PI controller on the view of the vocal cords (with anti-windup) whose demand drives the blade force through a rate-limited first-order neuromuscular lag; couple it with Laryngoscopy.fmu (view in, blade_force out)" version="0.1.0" license="MIT OR Apache-2.0" generationTool="laryngoscopy 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="HandForceController" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N/(m.s)">
      <BaseUnit kg="1" s="-3"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="N/s">
      <BaseUnit kg="1" m="1" s="-3"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="cm" factor="100"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi2Error or fmi2Fatal, with the reason (always logged)"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning or fmi2Discard (fmi2Discard always logged), e.g. a step that did not converge and was rolled back to the last communication point"/>
    <Category name="logEvents" description="Instantiation, mode changes (initialization, step, reset, terminate) and FMU state get, set and serialisation"/>
    <Category name="logSolver" description="Load sub-steps, Newton iterations and residuals, contact status of each communication step"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="20" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="view" valueReference="1" description="View of the vocal cords, m: connect the tongue unit's output view (Laryngoscopy.fmu). Held over each communication step. Every finite value is accepted" causality="input" variability="continuous">
      <Real unit="m" displayUnit="cm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="blade_force" valueReference="100" description="Hand force on the blade, N, in [0, force_limit]: the rate-limited first-order neuromuscular lag of force_demand. Connect it to the tongue unit's input blade_force (with use_builtin_load_curve = false there)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="force_demand" valueReference="101" description="Saturated PI demand u = clamp(proportional_gain * view_error + I, 0, force_limit), N" causality="output" variability="continuous" initial="calculated">
      <Real unit="N" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="view_error" valueReference="102" description="View error e = target_view - view, m (positive: the view is too short)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="cm"/>
    </ScalarVariable>
    <ScalarVariable name="at_force_limit" valueReference="103" description="The demand is at force_limit (the unclamped demand proportional_gain * view_error + I is at or above it; the integrator is then frozen while view_error &gt; 0)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="target_view" valueReference="200" description="Target view of the vocal cords, m (start: 1.6 cm, the paper's easy view, Rodrigues et al.); tunable" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m" displayUnit="cm" min="-0.05" max="0.05" start="0.016"/>
    </ScalarVariable>
    <ScalarVariable name="proportional_gain" valueReference="201" description="Proportional gain Kp of the PI demand, N/m (start 800: loop gain 0.5 on the tongue's plant gain of 6.1e-4 m/N at the coupled operating point, 8 N per cm of missing view); tunable" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N/m" min="0" max="1000000" start="800"/>
    </ScalarVariable>
    <ScalarVariable name="integral_gain" valueReference="202" description="Integral gain Ki of the PI demand, dI/dt = Ki * view_error, N/(m.s), with anti-windup by conditional integration (start 1200: a 2-s closed-loop integral time constant on the tongue's plant gain of 6.1e-4 m/N, 12 N/s per cm of missing view); tunable" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N/(m.s)" min="0" max="1000000" start="1200"/>
    </ScalarVariable>
    <ScalarVariable name="force_limit" valueReference="203" description="Largest hand force, N, in [0, 1000] (0: the hand does not push) (start 52: the top of the paper's 20 to 52 N range, Rodrigues et al.)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" max="1000" start="52"/>
    </ScalarVariable>
    <ScalarVariable name="force_rate_limit" valueReference="204" description="Largest rate of change of the hand force, |dF/dt|, N/s, in [0, 1e4] (0: the force stays at initial_force) (start 10: about the paper's load curve, which rises to ~50 N within ~5 to 11 s, Rodrigues et al. Fig. 7)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/s" min="0" max="10000" start="10"/>
    </ScalarVariable>
    <ScalarVariable name="neuromuscular_time_constant" valueReference="205" description="Time constant tau of the neuromuscular lag tau dF/dt = u - F, s (start 0.1: the neuromuscular lag of human-operator models, McRuer and Jex 1967); 0: the force follows the demand at the rate limit" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" max="10" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="initial_force" valueReference="206" description="Hand force and integrator at the start, N; must be &lt;= force_limit (checked at fmi2ExitInitializationMode) (start 0: the blade at rest, as the paper's load curve starts)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" max="1000" start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="" dependenciesKind=""/>
      <Unknown index="3" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="4" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies="1" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
