within NeuroCoSim;
package Examples "The column plants with constant inputs, ready to simulate"
  annotation (Documentation(info = "<html>
<p>Each example binds the five inputs of a column to tunable parameters <code>F_set</code>,
<code>z_set</code>, <code>L_set</code>, <code>V_set</code>, <code>eta_set</code> (defaults: the
nominal operating point), so a tool can simulate the plant open loop and a script can sweep the
constant input values without recompiling.</p>
</html>"));
end Examples;
