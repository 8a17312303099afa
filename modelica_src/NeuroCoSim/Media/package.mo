within NeuroCoSim;
package Media "Methanol-water property correlations (Ramchandran 1994, Appendix C)"
  annotation (Documentation(info = "<html>
<p>Polynomial fits a0 + a1&middot;c + a2&middot;c&sup2; + &hellip; (evaluated in Horner form) of
the methanol&ndash;water properties as functions of the composition of the phase the property
belongs to, at one fixed column pressure. <code>PartialMethanolWater</code> is the interface;
<code>MethanolWater1atm</code> (lab column, C.1&ndash;C.8) and <code>MethanolWater2atm</code>
(high-purity column, C.9&ndash;C.18 with C.8 for the molecular weight) implement it. A column model
selects one by redeclaring its replaceable package <code>Medium</code>.</p>
</html>"));
end Media;
