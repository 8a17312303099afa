within NeuroCoSim;
package Bioprocess "Bioprocess plants"
  annotation (Documentation(info = "<html>
<p>The chemostat of the bioprocess chapter (SPEC.md section 12): Monod growth with substrate and
growth-associated product balances.</p>
</html>"));
end Bioprocess;
