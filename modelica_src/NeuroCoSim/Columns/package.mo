within NeuroCoSim;
package Columns "Tray-to-tray methanol-water distillation column plants"
  annotation (Documentation(info = "<html>
<p><code>PartialTrayColumn</code> holds the equations of <code>docs/column-model.md</code> for any
number of stages; <code>LabColumn</code> and <code>HighPurityColumn</code> extend it with the
design data of Table 3.1, the geometry of docs/sources.md D1 and their correlation set.</p>
</html>"));
end Columns;
