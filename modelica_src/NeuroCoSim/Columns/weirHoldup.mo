within NeuroCoSim.Columns;
function weirHoldup "Inverse Francis weir: tray holdup whose crest carries a given liquid rate"
  input Real Lflow(unit = "lbmol/h") "Liquid rate over the weir";
  input Real rho(unit = "lb/ft3") "Liquid density";
  input Real MW(unit = "lb/lbmol") "Liquid molecular weight";
  input Real AT(unit = "ft2") "Tray liquid area";
  input Real hw(unit = "ft") "Weir height";
  input Real lw(unit = "ft") "Weir length";
  output Real M(unit = "lbmol") "Tray holdup";
protected
  Real Q(unit = "ft3/s") "Volumetric flow over the weir";
  Real how(unit = "ft") "Crest height over the weir";
algorithm
  Q := Lflow*MW/(rho*3600);
  how := (Q/(3.33*lw))^(2/3);
  M := (how + hw)*rho*AT/MW;
  annotation (Documentation(info = "<html>
<p>Used only for the default start holdups <code>M_start</code>: inverts
<code>Lt = 3600&middot;3.33&middot;lw&middot;how^1.5&middot;rhoL/AMW</code>,
<code>how = M&middot;AMW/(rhoL&middot;AT) - hw</code>.</p>
</html>"));
end weirHoldup;
