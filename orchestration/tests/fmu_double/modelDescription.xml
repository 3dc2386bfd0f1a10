<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="OrchestrationTestDouble" guid="{0b7e2b1c-orchestration-test-double}"
  description="Orchestration TEST DOUBLE: PD posture hold of icub-dynamics over LCM (does not walk)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="OrchestrationTestDouble" canHandleVariableCommunicationStepSize="false"/>
  <ModelVariables>
    <ScalarVariable name="lcm.url" valueReference="0" causality="parameter" variability="fixed"><String start="udpm://239.255.76.67:7667?ttl=0"/></ScalarVariable>
    <ScalarVariable name="lcm.prefix" valueReference="1" causality="parameter" variability="fixed"><String start=""/></ScalarVariable>
    <ScalarVariable name="simulator_timeout" valueReference="0" causality="parameter" variability="fixed"><Real start="5.0"/></ScalarVariable>
    <ScalarVariable name="control_period" valueReference="1" causality="parameter" variability="fixed"><Real start="0.001"/></ScalarVariable>
    <ScalarVariable name="gait.step_duration" valueReference="2" causality="parameter" variability="fixed"><Real start="1.2"/></ScalarVariable>
    <ScalarVariable name="gait.circle_radius" valueReference="3" causality="parameter" variability="fixed"><Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="gait.num_steps" valueReference="0" causality="parameter" variability="fixed"><Integer start="10"/></ScalarVariable>
    <ScalarVariable name="gait.path" valueReference="1" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="gait.turn_left" valueReference="0" causality="parameter" variability="fixed"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="walk" valueReference="1" causality="input" variability="discrete"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="adaptation_enable" valueReference="2" causality="input" variability="discrete"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="time" valueReference="10" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="com.measured.x" valueReference="11" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="com.measured.y" valueReference="12" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="com.measured.z" valueReference="13" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="footstep.next_nominal.impact_time" valueReference="14" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="footstep.current.yaw" valueReference="15" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="footstep.next_nominal.x" valueReference="16" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="footstep.next_nominal.y" valueReference="17" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="footstep.next_adapted.x" valueReference="18" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="footstep.next_adapted.y" valueReference="19" causality="output" variability="discrete" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="tick" valueReference="2" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="walking" valueReference="3" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="fallen" valueReference="4" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="adaptation_active" valueReference="5" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="12"/><Unknown index="13"/><Unknown index="14"/><Unknown index="15"/><Unknown index="16"/>
      <Unknown index="17"/><Unknown index="18"/><Unknown index="19"/><Unknown index="20"/><Unknown index="21"/>
      <Unknown index="22"/><Unknown index="23"/><Unknown index="24"/><Unknown index="25"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
