within NeuroCoSim.Examples;
model ChemostatConstantInputs "Chemostat with its inputs held at constant parameter values"
  extends NeuroCoSim.Bioprocess.Chemostat(D = D_set, S_feed = S_feed_set);
  parameter Real D_set(unit = "1/min") = 0.25 "Constant dilution rate";
  parameter Real S_feed_set(unit = "g/L") = 10.0 "Constant feed substrate";
  annotation (experiment(StopTime = 3600, Interval = 6, Tolerance = 1e-8));
end ChemostatConstantInputs;
