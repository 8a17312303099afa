within NeuroCoSim.Machines;
model InductionMotorDrive "Squirrel-cage induction motor (dq model) fed by a V/f frequency inverter, tachometer in rpm"
  constant Real pi = 3.14159265358979323846;
  constant Real hzPerVolt(unit = "Hz/V") = 5.0 "Inverter command scale: 0-10 V = 0-50 Hz";
  input Real u(unit = "V") "Inverter command voltage, 0-10 V (clamped)";
  input Real tau_load(unit = "N.m") "Load torque on the shaft";
  output Real speed(unit = "rpm") "Shaft speed (tachometer)";
  output Real torque(unit = "N.m") "Electromagnetic torque";
  output Real current(unit = "A") "Stator current magnitude, rms per phase";
  output Real frequency(unit = "Hz") "Inverter output frequency";
  parameter Real Rs(unit = "Ohm") = 140.02987341352522 "Stator resistance per phase";
  parameter Real Rr(unit = "Ohm") = 64.25410064449605 "Rotor resistance per phase, referred to the stator";
  parameter Real Ls(unit = "H") = 1.851676654949919 "Stator self inductance Lls + Lm";
  parameter Real Lr(unit = "H") = 1.851676654949919 "Rotor self inductance Llr + Lm";
  parameter Real Lm(unit = "H") = 1.7783159283212044 "Magnetizing inductance";
  parameter Real J(unit = "kg.m2") = 0.01 "Moment of inertia of rotor and load coupling";
  parameter Real b(unit = "N.m.s/rad") = 9.439373249635527e-05 "Viscous friction";
  parameter Real tau_inv(unit = "s") = 0.2 "Time constant of the inverter's frequency response";
  parameter Real V_n(unit = "V") = 219.3931022920578 "Rated phase voltage (rms)";
  parameter Real f_n(unit = "Hz") = 50.0 "Rated frequency";
  parameter Real boost(unit = "1") = 0.05 "V/f boost: phase voltage at 0 Hz as a share of V_n";
  parameter Real pole_pairs(unit = "1") = 2.0 "Pole pairs";
  Real psi_sd(unit = "Wb", start = 0.0, fixed = true) "Stator flux, d axis (frame of the supply)";
  Real psi_sq(unit = "Wb", start = 0.0, fixed = true) "Stator flux, q axis";
  Real psi_rd(unit = "Wb", start = 0.0, fixed = true) "Rotor flux, d axis";
  Real psi_rq(unit = "Wb", start = 0.0, fixed = true) "Rotor flux, q axis";
  Real omega_m(unit = "rad/s", start = 0.0, fixed = true) "Shaft speed";
  Real f_inv(unit = "Hz", start = 0.0, fixed = true) "Inverter frequency";
protected
  Real D(unit = "H2") "Ls Lr - Lm^2";
  Real isd(unit = "A");
  Real isq(unit = "A");
  Real ird(unit = "A");
  Real irq(unit = "A");
  Real fpos(unit = "Hz") "Inverter frequency, not below 0";
  Real vs(unit = "V") "Stator voltage vector (peak phase voltage), d axis";
  Real we(unit = "rad/s") "Electrical angular frequency of the supply";
equation
  D = Ls * Lr - Lm ^ 2;
  isd = (Lr * psi_sd - Lm * psi_rd) / D;
  isq = (Lr * psi_sq - Lm * psi_rq) / D;
  ird = (Ls * psi_rd - Lm * psi_sd) / D;
  irq = (Ls * psi_rq - Lm * psi_sq) / D;
  fpos = max(f_inv, 0.0);
  vs = sqrt(2.0) * (if noEvent(fpos < f_n) then V_n * (boost + (1 - boost) * fpos / f_n) else V_n);
  we = 2 * pi * f_inv;
  der(psi_sd) = vs - Rs * isd + we * psi_sq;
  der(psi_sq) = -Rs * isq - we * psi_sd;
  der(psi_rd) = -Rr * ird + (we - pole_pairs * omega_m) * psi_rq;
  der(psi_rq) = -Rr * irq - (we - pole_pairs * omega_m) * psi_rd;
  torque = 1.5 * pole_pairs * (psi_sd * isq - psi_sq * isd);
  J * der(omega_m) = torque - tau_load - b * omega_m;
  tau_inv * der(f_inv) = hzPerVolt * min(max(u, 0.0), 10.0) - f_inv;
  speed = omega_m * 60 / (2 * pi);
  current = sqrt(isd ^ 2 + isq ^ 2) / sqrt(2.0);
  frequency = f_inv;
  annotation (Documentation(info = "<html>
<p>The motor of the NARX paper (nameplate 380 V, 50 Hz, 4 poles, 0.1 kW, 1390 rpm, Y) as a standard
dq (space-phasor) squirrel-cage model in the reference frame of the supply (rotating at
2&pi;f), fed by a V/f inverter: command u (0&ndash;10 V = 0&ndash;50 Hz) through a first-order
frequency response (0.2 s), phase voltage V<sub>n</sub>(boost + (1 &minus; boost) f/f<sub>n</sub>)
up to f<sub>n</sub>. Amplitude-invariant transform: T<sub>e</sub> = 3/2 p (&psi;<sub>sd</sub>i<sub>sq</sub>
&minus; &psi;<sub>sq</sub>i<sub>sd</sub>).</p>
<p><b>Parameters from the nameplate</b> (python/neurocosim/plants/motor.py, <code>derive_circuit</code>):
the paper gives the nameplate only. With catalogue values every small 4-pole motor has
(56 frame, 0.09&ndash;0.12 kW: efficiency 0.58, power factor 0.68, breakdown torque 2.2 &times; rated;
assumed, not in the source) the per-phase T equivalent circuit (R1, R2', Xl1 = Xl2', Xm) is the one
that gives, at the rated slip 110/1500, the rated torque P/&omega; = 0.687 N.m plus friction, the rated
current P/(&radic;3 V &eta; cos&phi;) = 0.385 A at cos&phi; = 0.68, and the breakdown ratio 2.2 (four
conditions, four unknowns; the approach of Lee, Frank, Sen et al., Estimation of induction motor
equivalent circuit parameters from nameplate data, NAPS 2012): R1 = 140.0 &Omega;, R2' = 64.3 &Omega;,
Xl = 23.0 &Omega;, Xm = 558.7 &Omega; at 50 Hz. The machine then starts with 1.86 &times; rated torque
and 2.8 &times; rated current and breaks down at 1.51 N.m (slip 0.45). Friction takes 2 % of the
rated power at rated speed; J = 0.01 kg.m2 is rotor plus load coupling (docs/sources.md D12).</p>
<p><b>The paper's 2 N.m &ldquo;full load&rdquo;</b> exceeds this machine's breakdown torque and would
stall it; the load tests use the rated torque 0.687 N.m.</p>
<p>Starts at rest, unexcited. Units: SI, speed in rpm, time in s.</p>
</html>"));
end InductionMotorDrive;
