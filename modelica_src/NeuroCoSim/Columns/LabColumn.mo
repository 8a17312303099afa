within NeuroCoSim.Columns;
model LabColumn "7-stage lab methanol-water column at 1 atm (Ramchandran 1994, Ch. IV; geometry SPEC 1.8)"
  extends PartialTrayColumn(
    redeclare package Medium = NeuroCoSim.Media.MethanolWater1atm,
    N = 7,
    NF = 4,
    AT = 0.03,
    hw = 0.0833,
    lw = 0.2,
    MB = 0.045,
    MD = 0.0015,
    F_nominal = 0.35,
    z_nominal = 0.3,
    L_nominal = 0.132,
    V_nominal = 0.243,
    eta_nominal = 0.80,
    xB_guess = 0.04,
    xD_guess = 0.89);
  annotation (Documentation(info = "<html>
<p>Lab column of Table 3.1: 7 stages including the reboiler, feed on stage 4, subcooled feed
and reflux (120 degF), 1 atm correlations C.1&ndash;C.8. Effective (calibrated) holdups of
SPEC &sect;1.8: AT = 0.03 ft2, hw = 1 in, lw = 0.2 ft, MB = 0.045 lbmol, MD = 0.0015 lbmol.
Nominal inputs F = 0.35, z = 0.3, L = 0.132, V = 0.243 lbmol/h, eta = 0.80.</p>
</html>"));
end LabColumn;
