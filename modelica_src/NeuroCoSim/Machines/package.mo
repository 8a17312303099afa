within NeuroCoSim;
package Machines "Electrical drives"
  annotation (Documentation(info = "<html>
<p>The induction-motor drive of the NARX identification and direct inverse control study
(S3 &sect;5): a squirrel-cage machine in dq form fed by a V/f frequency inverter.</p>
</html>"));
end Machines;
