within NeuroCoSim.Media;
package MethanolWater1atm
  "Methanol-water at 1 atm, lab column: C.1-C.8 (Henley & Seader 1981; HYSIM/NRTL), hL120 by docs/sources.md D4"
  extends PartialMethanolWater(pressure = 1);

  redeclare function extends yStar
    "C.1; below x = 0.02 the line 6.2955 x through the origin unless faithful; clipped to [0, 1]"
  algorithm
    y := noEvent(if (not faithful) and x < 0.02 then 6.2955*x
      else 0.0207 + x*(5.6509 + x*(-20.2753 + x*(37.8756 + x*(-33.4747 + x*11.2092)))));
    y := noEvent(min(max(y, 0), 1));
  end yStar;

  redeclare function extends T "C.2: bubble-point temperature at 1 atm"
  algorithm
    T := 210.76 + x*(-243.45 + x*(515.74 + x*(-547.70 + x*213.33)));
  end T;

  redeclare function extends rhoL "C.3: saturated liquid density at 1 atm"
  algorithm
    rho := 59.215 + x*(-23.01 + x*(13.298 + x*(-3.104)));
  end rhoL;

  redeclare function extends hL "C.6: saturated liquid enthalpy at 1 atm"
  algorithm
    h := 3218.5 + x*(-2918.9 + x*(3631.7 + x*(-1692.5)));
  end hL;

  redeclare function extends HV "C.7: saturated vapour enthalpy at 1 atm"
  algorithm
    H := 20669.1 + y*(-3338.3);
  end HV;

  redeclare function extends hL120
    "Liquid at 120 degF: 1584 + 123 x (docs/sources.md D4, 88 degF x cp above a 32 degF liquid reference)"
  algorithm
    h := 1584 + x*123;
  end hL120;

  redeclare function extends hF "Lab feed: liquid subcooled to 120 degF, hL120(z)"
  algorithm
    h := hL120(z);
  end hF;

  annotation (Documentation(info = "<html>
<p>Lab column (Table 3.1): VLE and enthalpies after Henley &amp; Seader (1981), density and
molecular weight from HYSIM/NRTL at 1 atma. C.1 has a non-zero intercept (y*(0) = 0.0207);
by default it is replaced below x = 0.02 by y* = 6.2955 x, which passes through the origin and
meets C.1 at x = 0.02 (<code>faithful = true</code> keeps C.1 unpatched). The enthalpy of the
liquid at 120 degF is not given by the source; the default of docs/sources.md D4, 1584 + 123 x BTU/lbmol is used.</p>
</html>"));
end MethanolWater1atm;
