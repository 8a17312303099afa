within NeuroCoSim.Columns;
partial model PartialTrayColumn
  "Generic tray-to-tray binary column: ideal reboiler, N-1 Murphree trays, total condenser, L-V configuration"

  replaceable package Medium = NeuroCoSim.Media.PartialMethanolWater
    constrainedby NeuroCoSim.Media.PartialMethanolWater "Correlation set of the column pressure";

  // ---- structure
  parameter Integer N(min = 3) "Number of stages including the reboiler (stage 1 = reboiler, N = top tray)";
  parameter Integer NF(min = 2) "Feed stage, counted from the reboiler (2 <= NF <= N)";

  // ---- geometry and holdups (docs/sources.md D1)
  parameter Real AT(unit = "ft2") "Tray liquid area";
  parameter Real hw(unit = "ft") "Weir height";
  parameter Real lw(unit = "ft") "Weir length";
  parameter Real MB(unit = "lbmol") "Reboiler holdup (constant, perfect level control)";
  parameter Real MD(unit = "lbmol") "Condenser/reflux-drum holdup (constant, perfect level control)";
  parameter Boolean faithfulVLE = false
    "true: the published VLE correlation without the low-x patch (only the 1 atm medium has one)";

  // ---- nominal operating point (start values of the inputs and of the default start holdups)
  parameter Real F_nominal(unit = "lbmol/h") "Nominal feed rate";
  parameter Real z_nominal(unit = "1") "Nominal feed mole fraction of methanol";
  parameter Real L_nominal(unit = "lbmol/h") "Nominal reflux rate";
  parameter Real V_nominal(unit = "lbmol/h") "Nominal boilup rate";
  parameter Real eta_nominal(unit = "1") "Nominal Murphree vapour efficiency";

  // ---- initial state
  parameter Real xB_guess(unit = "1") "Bottoms composition of the default linear start profile";
  parameter Real xD_guess(unit = "1") "Distillate composition of the default linear start profile";
  parameter Real x_start[N + 1](each unit = "1") = linspace(xB_guess, xD_guess, N + 1)
    "Start compositions x[1..N+1] (reboiler ... drum)";
  parameter Real M_start[N - 1](each unit = "lbmol") = weirHoldup(
    {L_nominal*(if i < NF then 1.5 else 1.0) for i in 2:N}, Medium.rhoL(x_start[2:N]),
    Medium.AMW(x_start[2:N]), AT, hw, lw)
    "Start tray holdups of trays 2..N (M_start[k] is stage k+1); default: crest carrying 1.5 L below the feed, L above";

  constant Real Mmin(unit = "lbmol") = 1e-9 "Floor of the tray holdup in the division of dx/dt";
  constant Real secondsPerHour(unit = "s/h") = 3600 "Flows are per hour, time is in seconds";

  // ---- inputs
  input Real F(unit = "lbmol/h", start = F_nominal) "Feed rate (all liquid, enters stage NF)";
  input Real z(unit = "1", start = z_nominal) "Feed mole fraction of methanol";
  input Real L(unit = "lbmol/h", start = L_nominal) "Reflux rate";
  input Real V(unit = "lbmol/h", start = V_nominal) "Boilup rate (vapour leaving the reboiler)";
  input Real eta(unit = "1", start = eta_nominal) "Murphree vapour efficiency of every tray (reboiler ideal)";

  // ---- outputs
  output Real xD(unit = "1") "Distillate mole fraction of methanol, x[N+1]";
  output Real xB(unit = "1") "Bottoms mole fraction of methanol, x[1]";
  output Real D(unit = "lbmol/h") "Distillate rate, max(0, Vt[N] - L)";
  output Real B(unit = "lbmol/h") "Bottoms rate, max(0, Lt[2] - V)";
  output Real hydraulicLimit(unit = "1") "1 when B or D is clipped at zero, else 0";

  // ---- states
  Real x[N + 1](each unit = "1", start = x_start, each fixed = true)
    "Liquid mole fraction of methanol: 1 reboiler, 2..N trays, N+1 reflux drum";
  Real M[N + 1](each unit = "lbmol", start = cat(1, {MB}, M_start, {MD}))
    "Liquid holdup: M[1] = MB and M[N+1] = MD constant, M[2..N] tray states";

  // ---- algebraic part
  Real xc[N + 1](each unit = "1") "Compositions clipped to [0, 1]: the arguments of the media functions";
  Real yEq[N](each unit = "1") "Equilibrium vapour composition y*(x[i])";
  Real y[N](each unit = "1") "Vapour mole fraction of methanol leaving stage i";
  Real T[N](each unit = "degF") "Stage temperature T(x[i])";
  Real rho[N](each unit = "lb/ft3") "Liquid density rhoL(x[i])";
  Real MW[N](each unit = "lb/lbmol") "Liquid molecular weight AMW(x[i])";
  Real how[N](each unit = "ft") "Crest height over the weir (how[1] = 0: the reboiler has no weir)";
  Real Lt[N + 1](each unit = "lbmol/h")
    "Liquid leaving stage i: Lt[1] = B, Lt[2..N] Francis weir, Lt[N+1] = L (reflux into the top tray)";
  Real Vt[N](each unit = "lbmol/h") "Vapour leaving stage i: Vt[1] = V, Vt[2..N] from the energy balance";
  Real h[N + 1](each unit = "BTU/lbmol")
    "Enthalpy of the liquid leaving stage i: hL(x[i]) for i <= N, hL120(x[N+1]) for the subcooled reflux";
  Real H[N](each unit = "BTU/lbmol") "Enthalpy of the vapour leaving stage i, HV(y[i])";
  Real hFeed(unit = "BTU/lbmol") "Feed enthalpy hF(z)";
  Real Ff[N](each unit = "lbmol/h") "Feed entering stage i (F at NF, else 0)";
  Real Mdot[N + 1](each unit = "lbmol/h") "Total material balance dM/dt per hour (0 at reboiler and drum)";

initial equation
  for i in 2:N loop
    M[i] = M_start[i - 1];
  end for;

equation
  // clipped compositions and stage properties
  for i in 1:N + 1 loop
    xc[i] = noEvent(min(max(x[i], 0), 1));
  end for;
  for i in 1:N loop
    yEq[i] = Medium.yStar(xc[i], faithfulVLE);
    T[i] = Medium.T(xc[i]);
    rho[i] = Medium.rhoL(xc[i]);
    MW[i] = Medium.AMW(xc[i]);
    h[i] = Medium.hL(xc[i]);
    H[i] = Medium.HV(y[i]);
    Ff[i] = if i == NF then F else 0;
  end for;
  h[N + 1] = Medium.hL120(xc[N + 1]);
  hFeed = Medium.hF(z);

  // 1. vapour compositions: ideal reboiler, Murphree trays
  y[1] = yEq[1];
  for i in 2:N loop
    y[i] = y[i - 1] + eta*(yEq[i] - y[i - 1]);
  end for;

  // 2. Francis weir liquid rates; the reflux enters the top tray
  how[1] = 0;
  for i in 2:N loop
    how[i] = noEvent(max(0, M[i]*MW[i]/(rho[i]*AT) - hw));
    Lt[i] = 3600*3.33*lw*how[i]^1.5*rho[i]/MW[i];
  end for;
  Lt[N + 1] = L;

  // 3. vapour rates from the algebraic energy balance (Eq. 4.9), bottom up
  Vt[1] = V;
  for i in 2:N loop
    Vt[i] = noEvent(max(0, (Lt[i + 1]*h[i + 1] + Ff[i]*hFeed + Vt[i - 1]*H[i - 1] - Lt[i]*h[i])/H[i]));
  end for;

  // 4. products (perfect level control), clipped at zero
  B = noEvent(max(0, Lt[2] - V));
  D = noEvent(max(0, Vt[N] - L));
  Lt[1] = B;
  hydraulicLimit = noEvent(if Lt[2] - V < 0 or Vt[N] - L < 0 then 1 else 0);

  // 5. derivatives: balances per hour, time in seconds
  M[1] = MB;
  M[N + 1] = MD;
  Mdot[1] = 0;
  Mdot[N + 1] = 0;
  secondsPerHour*MB*der(x[1]) = Lt[2]*x[2] - V*y[1] - B*x[1];
  for i in 2:N loop
    Mdot[i] = Lt[i + 1] + Ff[i] + Vt[i - 1] - Lt[i] - Vt[i];
    secondsPerHour*der(M[i]) = Mdot[i];
    secondsPerHour*der(x[i]) = (Lt[i + 1]*x[i + 1] + Ff[i]*z + Vt[i - 1]*y[i - 1] - Lt[i]*x[i] - Vt[i]*y[i]
      - x[i]*Mdot[i])/noEvent(max(M[i], Mmin));
  end for;
  secondsPerHour*MD*der(x[N + 1]) = Vt[N]*y[N] - (L + D)*x[N + 1];

  xD = x[N + 1];
  xB = x[1];

  annotation (Documentation(info = "<html>
<p>The equations of <code>docs/column-model.md</code> (S1 &sect;4.1): stage 1 is the ideal
reboiler (holdup MB), stages 2..N are trays with one Murphree vapour efficiency
<code>eta</code>, Francis-weir hydraulics and an algebraic energy balance, stage N+1 is the total
condenser/reflux drum (holdup MD). Perfect level control makes B and D absorb all imbalances.
States: <code>x[1..N+1]</code> and the tray holdups <code>M[2..N]</code> (2N in all).</p>
<p>Flows are in lbmol/h and the balances are written per hour; model time is in
<b>seconds</b>, hence the factor <code>secondsPerHour</code> on every derivative.</p>
<p>Where the FMU clips the states after every integration step, this continuous model evaluates
the media at the clipped compositions <code>xc</code>; the balances use <code>x</code>.
All max/min/if of the state are wrapped in <code>noEvent</code>: the model is evaluated like the
FMU's fixed-step code, without event iteration.</p>
</html>"));
end PartialTrayColumn;
