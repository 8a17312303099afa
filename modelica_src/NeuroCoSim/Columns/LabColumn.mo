within NeuroCoSim.Columns;
model LabColumn "7-stage lab methanol-water column at 1 atm (Ramchandran 1994, Ch. IV; geometry calibrated on S1 Tables 4.1, 4.3, 4.5)"
  extends PartialTrayColumn(
    redeclare package Medium = NeuroCoSim.Media.MethanolWater1atm,
    N = 7,
    NF = 3,
    AT = 0.03,
    hw = 0.0417,
    lw = 0.2,
    MB = 0.08,
    MD = 0.0026666666666666666, // = MB/30 (S1 3.2)
    F_nominal = 0.35,
    z_nominal = 0.3,
    L_nominal = 0.132,
    V_nominal = 0.243,
    eta_nominal = 0.80,
    xB_guess = 0.04,
    xD_guess = 0.89);
  annotation (Documentation(info = "<html>
<p>Lab column of Table 3.1: 7 stages including the reboiler, feed on stage 3, subcooled feed
and reflux (120 degF), 1 atm correlations C.1&ndash;C.8. The feed stage and the effective holdups
are not given by the source; they are calibrated on its open-loop data (S1 Tables 4.1, 4.3, 4.5 and
the &sect;4.4 worked example; docs/fidelity/calibration.md): AT = 0.03 ft2, hw = 0.5 in, lw = 0.2 ft,
MB = 0.08 lbmol, MD = MB/30 (S1 &sect;3.2).
Nominal inputs F = 0.35, z = 0.3, L = 0.132, V = 0.243 lbmol/h, eta = 0.80.</p>
</html>"));
end LabColumn;
