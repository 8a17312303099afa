within NeuroCoSim.Examples;
model LabColumnConstantInputs "LabColumn with its inputs held at constant parameter values (lab column, settles in about 20 h)"
  extends NeuroCoSim.Columns.LabColumn(F = F_set, z = z_set, L = L_set, V = V_set, eta = eta_set);
  parameter Real F_set(unit = "lbmol/h") = F_nominal "Constant feed rate";
  parameter Real z_set(unit = "1") = z_nominal "Constant feed mole fraction of methanol";
  parameter Real L_set(unit = "lbmol/h") = L_nominal "Constant reflux rate";
  parameter Real V_set(unit = "lbmol/h") = V_nominal "Constant boilup rate";
  parameter Real eta_set(unit = "1") = eta_nominal "Constant Murphree vapour efficiency";
  annotation (experiment(StopTime = 72000, Interval = 60, Tolerance = 1e-8));
end LabColumnConstantInputs;
