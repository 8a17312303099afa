within NeuroCoSim.Columns;
model HighPurityColumn
  "45-stage high-purity methanol-water column at 2 atm (Ramchandran 1994, Ch. IV; geometry docs/sources.md D1)"
  extends PartialTrayColumn(
    redeclare package Medium = NeuroCoSim.Media.MethanolWater2atm,
    N = 45,
    NF = 19,
    AT = 1.8,
    hw = 0.167,
    lw = 1.0,
    MB = 6,
    MD = 2.4,
    F_nominal = 800,
    z_nominal = 0.12,
    L_nominal = 180,
    V_nominal = 258,
    eta_nominal = 0.85,
    xB_guess = 0.0015,
    xD_guess = 0.9997);
  annotation (Documentation(info = "<html>
<p>High-purity column of Table 3.1: 45 stages including the reboiler, feed on stage 19,
saturated-liquid feed, reflux subcooled to 120 degF, 2 atm correlations C.9&ndash;C.18.
Geometry: hw = 2 in and lw = 1 ft as in docs/sources.md D1; the holdups of D1 (AT = 3 ft2,
MB = 10, MD = 4 lbmol) scaled by one common factor 0.6 (AT = 1.8 ft2, MB = 6, MD = 2.4 lbmol) so
that the FOPDT time constants at the xD = 0.999 / xB = 0.001 base match Table 4.4 in the
geometric mean (docs/fidelity/report.md). The steady state does not depend on the holdups. Nominal inputs F = 800, z = 0.12, L = 180, V = 258 lbmol/h, eta = 0.85
(open-loop characterisation; the controller scenarios use 0.80). Below x = 1e-4 the VLE
uses the line through the origin that meets C.9 there (C.9 has y*(0) = 1.42e-4, so pure water
would boil off methanol); <code>faithfulVLE = true</code> keeps C.9 unpatched.</p>
</html>"));
end HighPurityColumn;
