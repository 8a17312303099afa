within NeuroCoSim.Media;
package MethanolWater2atm
  "Methanol-water at 2 atm, high-purity column: C.9-C.18 (HYSIM/NRTL), AMW from C.8"
  extends PartialMethanolWater(pressure = 2);

  redeclare function extends yStar
    "C.9 below 0.098 (below x = 1e-4 the line through the origin that meets C.9 there, unless faithful), C.10 (last coefficient +3.256565) on [0.102, 0.978), C.11 from 0.982, linear blends on the +-0.002 bands around the breaks 0.1 and 0.98; clipped to [0, 1]"
  protected
    constant Real b1 = 0.1 "Break between C.9 and C.10";
    constant Real b2 = 0.98 "Break between C.10 and C.11";
    constant Real hb = 0.002 "Half width of the blend bands";
    constant Real x0 = 1e-4 "End of the origin patch of C.9 (C.9 has y*(0) = 1.42e-4 > 0)";
    Real c9 "C.9";
    Real c10 "C.10";
    Real c11 "C.11";
    Real w1 "Blend weight of C.10 against C.9";
    Real w2 "Blend weight of C.11 against C.10";
  algorithm
    c9 := noEvent(if x < x0 and not faithful
      then x*(0.000142 + x0*(6.596215 + x0*(-36.315685 + x0*103.809028)))/x0
      else 0.000142 + x*(6.596215 + x*(-36.315685 + x*103.809028)));
    c10 := 0.118525 + x*(3.658772 + x*(-9.584915 + x*(14.42337 + x*(-10.870606 + x*3.256565))));
    c11 := 0.758018 + x*(0.006244 + x*0.23573);
    w1 := noEvent(min(max((x - (b1 - hb))/(2*hb), 0), 1));
    w2 := noEvent(min(max((x - (b2 - hb))/(2*hb), 0), 1));
    y := noEvent(if x < 0.5*(b1 + b2) then (1 - w1)*c9 + w1*c10 else (1 - w2)*c10 + w2*c11);
    y := noEvent(min(max(y, 0), 1));
  end yStar;

  redeclare function extends T "C.12: bubble-point temperature at 2 atm"
  algorithm
    T := 240.96 + x*(-249.05 + x*(518.71 + x*(-545.46 + x*210.95)));
  end T;

  redeclare function extends rhoL "C.13: saturated liquid density at 2 atm"
  algorithm
    rho := 58.322 + x*(-23.133 + x*(13.125 + x*(-3.017)));
  end rhoL;

  redeclare function extends hL "C.16: saturated liquid enthalpy at 2 atm"
  algorithm
    h := 3793.26 + x*(-3025.26 + x*(12111.98 + x*(-19761.89 + x*(15960.15 + x*(-5058.99)))));
  end hL;

  redeclare function extends HV "C.17: saturated vapour enthalpy at 2 atm"
  algorithm
    H := 21296.22 + y*(-2059.04 + y*(-786.02 + y*252.15));
  end HV;

  redeclare function extends hL120 "C.18: liquid subcooled to 120 degF at 2 atm"
  algorithm
    h := 1588.99 + x*839.7;
  end hL120;

  redeclare function extends hF "High-purity feed: saturated liquid, hL(z)"
  algorithm
    h := hL(z);
  end hF;

  annotation (Documentation(info = "<html>
<p>High-purity column (Table 3.1): all data from HYSIM with NRTL at 2 atma. The published VLE
pieces jump at their breaks (0.40042 &rarr; 0.40192 at x = 0.1, 0.99091 &rarr; 0.99053 at
x = 0.98), and a tray sitting on a jump has no steady state; they are therefore blended linearly,
<code>(1 - w) left + w right</code> with <code>w = (x - (b - 0.002))/0.004</code> clipped to
[0, 1], on the &plusmn;0.002 bands around the breaks b (the option of docs/sources.md D4). The sign of the last C.10 coefficient is + (figure caption, Table C.4), and the
molecular weight is C.8 (no separate 2-atm fit is given). C.9 has y*(0) = 1.42e-4 &gt; 0: below
x = 1e-4 (a fifth of the lowest bottoms composition of Table 3.1) it is replaced by the line
through the origin that meets it there, unless <code>faithful</code>.</p>
</html>"));
end MethanolWater2atm;
