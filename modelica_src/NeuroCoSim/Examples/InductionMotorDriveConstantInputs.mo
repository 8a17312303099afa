within NeuroCoSim.Examples;
model InductionMotorDriveConstantInputs "InductionMotorDrive from rest with its inputs held at constant parameter values"
  extends NeuroCoSim.Machines.InductionMotorDrive(u = u_set, tau_load = tau_load_set);
  parameter Real u_set(unit = "V") = 10.0 "Constant inverter command (10 V = 50 Hz)";
  parameter Real tau_load_set(unit = "N.m") = 0.0 "Constant load torque";
  annotation (experiment(StopTime = 3, Interval = 0.01, Tolerance = 1e-8));
end InductionMotorDriveConstantInputs;
