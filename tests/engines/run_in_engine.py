"""Run an SSP in libcosim (libcosimpy) or Ecos (ecospy) with a fixed step and print the listed
signals after every step as JSON. Used in a subprocess by tests/test_open_loop_ssp.py, so that a
crash of an engine fails one test instead of the test session.

    python run_in_engine.py libcosim|ecos <file.ssp> <steps> <step s> component.variable ...
"""
import json, sys
engine, path, steps, h = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
signals = [tuple(a.split(".", 1)) for a in sys.argv[5:]]
rows = []
if engine == "libcosim":
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
    log_output_level(CosimLogLevel.FATAL)
    ex = CosimExecution.from_ssp_file(path, step_size=int(round(h * 1e9)))
    obs = CosimObserver.create_last_value(); ex.add_observer(obs)
    infos = {i.name.decode(): i.index for i in ex.slave_infos()}
    vrs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in infos.items()}
    for k in range(steps):
        assert ex.step(1)
        rows.append([obs.last_real_values(infos[c], [vrs[c][v]])[0] for c, v in signals])
else:
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.lib import EcosLib
    EcosLib.set_log_level("err")
    sim = EcosSimulation(ssp_path=path, step_size=h)
    assert sim.init(parameter_set="initialValues"), EcosLib.get_last_error()
    for k in range(steps):
        sim.step()
        rows.append([sim.get_real(f"{c}::{v}") for c, v in signals])
    sim.terminate(); sim.free()
print(json.dumps(rows))
