<?xml version="1.0" encoding="utf-8"?>
<!-- The tongue pressed by the anaesthetist's hand, the easy case
     (scripts/cosim_engines.py, write_osp). libcosim steps it Jacobi. -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>0.01</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="tongue" source="../../../fmu/Laryngoscopy.fmu">
      <InitialValues>
        <InitialValue variable="use_builtin_load_curve"><Boolean value="false"/></InitialValue>
        <InitialValue variable="patient_file"><String value="calibrated-v1"/></InitialValue>
        <InitialValue variable="material"><Integer value="2"/></InitialValue>
        <InitialValue variable="stiffness"><Real value="400000.0"/></InitialValue>
        <InitialValue variable="prosthesis_thickness"><Real value="0.0"/></InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="hand" source="../../../fmu/HandForceController.fmu"/>
  </Simulators>
  <Connections>
    <VariableConnection>
      <Variable simulator="tongue" name="view"/>
      <Variable simulator="hand" name="view"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="hand" name="blade_force"/>
      <Variable simulator="tongue" name="blade_force"/>
    </VariableConnection>
  </Connections>
</OspSystemStructure>
