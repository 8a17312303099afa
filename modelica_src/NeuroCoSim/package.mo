within;
package NeuroCoSim "Methanol-water distillation column plants of the NeuroCoSim FMI co-simulation set"
  annotation (
    version = "0.1.0",
    Documentation(info = "<html>
<p>Modelica source of the two tray-to-tray methanol&ndash;water column plants
(Ramchandran 1994, Chapter IV and Appendix C, after Luyben 1990) that the NeuroCoSim FMUs
simulate. The equations are those of <code>docs/column-model.md</code>; the FMUs are generated
from a CasADi implementation of the same page, and the test suite checks that both agree.</p>
<ul>
<li><code>Media</code>: composition-only property correlations at 1 atm (lab column) and
2 atm (high-purity column).</li>
<li><code>Columns</code>: the generic tray column and the two parameterised plants
<code>LabColumn</code> and <code>HighPurityColumn</code>.</li>
<li><code>Examples</code>: the plants with their inputs held at constant parameter values,
ready to simulate.</li>
</ul>
<p>Units: flows lbmol/h, holdups lbmol, mole fractions of methanol, enthalpies BTU/lbmol,
densities lb/ft3, lengths ft, temperatures degF; <b>time in seconds</b> (as the FMUs).</p>
</html>"));
end NeuroCoSim;
