within NeuroCoSim;
package Bioprocess "Bioprocess plants"
  annotation (Documentation(info = "<html>
<p>The chemostat of the bioprocess chapter (S2, chemostat example): Monod growth with substrate and
growth-associated product balances.</p>
</html>"));
end Bioprocess;
