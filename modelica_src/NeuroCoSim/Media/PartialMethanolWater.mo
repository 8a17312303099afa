within NeuroCoSim.Media;
partial package PartialMethanolWater
  "Interface of a methanol-water correlation set at a fixed pressure (properties depend on composition only)"

  constant Real pressure(unit = "atm") = 1 "Column pressure the correlations hold for";

  replaceable partial function yStar "Equilibrium vapour mole fraction of methanol y*(x), clipped to [0, 1]"
    input Real x(unit = "1") "Liquid mole fraction of methanol";
    input Boolean faithful = false
      "true: the published correlation without low-x patch (media without a patch ignore it)";
    output Real y(unit = "1") "Equilibrium vapour mole fraction of methanol";
  end yStar;

  replaceable partial function T "Saturation (bubble-point) temperature"
    input Real x(unit = "1") "Liquid mole fraction of methanol";
    output Real T(unit = "degF") "Bubble-point temperature";
  end T;

  replaceable partial function rhoL "Saturated liquid density"
    input Real x(unit = "1") "Liquid mole fraction of methanol";
    output Real rho(unit = "lb/ft3") "Saturated liquid density";
  end rhoL;

  replaceable partial function hL "Saturated liquid molar enthalpy"
    input Real x(unit = "1") "Liquid mole fraction of methanol";
    output Real h(unit = "BTU/lbmol") "Saturated liquid enthalpy";
  end hL;

  replaceable partial function HV "Saturated vapour molar enthalpy"
    input Real y(unit = "1") "Vapour mole fraction of methanol";
    output Real H(unit = "BTU/lbmol") "Saturated vapour enthalpy";
  end HV;

  replaceable partial function hL120 "Molar enthalpy of the liquid subcooled to 120 degF"
    input Real x(unit = "1") "Liquid mole fraction of methanol";
    output Real h(unit = "BTU/lbmol") "Enthalpy of the liquid at 120 degF";
  end hL120;

  replaceable partial function hF "Molar enthalpy of the all-liquid column feed"
    input Real z(unit = "1") "Feed mole fraction of methanol";
    output Real h(unit = "BTU/lbmol") "Feed enthalpy";
  end hF;

  replaceable function AMW "Average molecular weight, C.8 (composition only, so common to both pressures)"
    input Real x(unit = "1") "Liquid mole fraction of methanol";
    output Real MW(unit = "lb/lbmol") "Average molecular weight";
  algorithm
    MW := 18.015 + x*14.027;
  end AMW;

  annotation (Documentation(info = "<html>
<p>Every property is a function of the (clipped) composition of its phase only: liquid
properties take x, vapour properties take y. <code>AMW</code> (C.8) is implemented here because
the source gives one fit for both pressures.</p>
</html>"));
end PartialMethanolWater;
