within NeuroCoSim.Bioprocess;
model Chemostat "Chemostat: Monod growth, substrate and growth-associated product balances"
  constant Real secondsPerMinute(unit = "s/min") = 60.0;
  input Real D(unit = "1/min") "Dilution rate";
  input Real S_feed(unit = "g/L") "Substrate concentration of the feed";
  output Real S(unit = "g/L") "Substrate concentration";
  output Real X(unit = "g/L") "Biomass concentration";
  output Real P(unit = "g/L") "Product concentration";
  parameter Real mu_max(unit = "1/min") = 0.5 "Maximum specific growth rate (Monod)";
  parameter Real K_s(unit = "g/L") = 1.0 "Monod saturation constant";
  parameter Real Y_xs(unit = "1") = 0.5 "Biomass yield on substrate, g/g";
  parameter Real Y_px(unit = "1") = 0.3 "Product yield on biomass, g/g";
  parameter Real X_start(unit = "g/L") = 4.5 "Initial biomass";
  parameter Real S_start(unit = "g/L") = 1.0 "Initial substrate";
  parameter Real P_start(unit = "g/L") = 1.35 "Initial product";
  Real x(unit = "g/L", start = X_start, fixed = true) "Biomass";
  Real s(unit = "g/L", start = S_start, fixed = true) "Substrate";
  Real p(unit = "g/L", start = P_start, fixed = true) "Product";
  Real mu(unit = "1/min") "Specific growth rate";
protected
  Real xp(unit = "g/L") "Biomass, not below 0";
  Real sp(unit = "g/L") "Substrate, not below 0";
  Real pp(unit = "g/L") "Product, not below 0";
  Real Dp(unit = "1/min") "Dilution rate, not below 0";
  Real SFp(unit = "g/L") "Feed substrate, not below 0";
equation
  xp = max(x, 0.0);
  sp = max(s, 0.0);
  pp = max(p, 0.0);
  Dp = max(D, 0.0);
  SFp = max(S_feed, 0.0);
  mu = mu_max * sp / (K_s + sp);
  secondsPerMinute * der(x) = (mu - Dp) * xp;
  secondsPerMinute * der(s) = Dp * (SFp - sp) - mu * xp / Y_xs;
  secondsPerMinute * der(p) = Y_px * mu * xp - Dp * pp;
  X = xp;
  S = sp;
  P = pp;
  annotation (Documentation(info = "<html>
<p>&mu;(s) = &mu;<sub>M</sub> s/(K<sub>s</sub> + s); dx/dt = (&mu; &minus; D) x; ds/dt = D (s<sub>F</sub> &minus; s)
&minus; &mu; x / Y<sub>xs</sub>; dp/dt = Y<sub>px</sub> &mu; x &minus; D p, rates per minute, time in seconds
(as the FMU). [S2] names &mu;<sub>M</sub>, K<sub>s</sub>, Y, D and V but prints the balances as
images; these are the standard chemostat with the defaults of docs/sources.md D13: nominal D = 0.25 1/min gives
s = 1.0, x = 4.5, p = 1.35 g/L; washout at D &ge; &mu;<sub>M</sub> s<sub>F</sub>/(K<sub>s</sub> + s<sub>F</sub>)
= 0.4545 1/min.</p>
</html>"));
end Chemostat;
