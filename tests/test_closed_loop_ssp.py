"""The S1 Chapter VI closed-loop SSPs (Tables 6.1–6.4 × GMC_NN, PI_FF): up to date with their generator,
runnable, open loop until the 10-h switch-on, identical disturbance and noise sequences for both
controllers."""
from __future__ import annotations

import numpy as np
import pytest

from neurocosim.experiments.columns.closed_loop_ssp import (CONTROLLERS, SSP_DIR, TABLE_COLUMN, VARIANT_TESTS, VARIANTS, all_tests,
                                                     closed_loop_system, fmus_of, system_name)
from neurocosim.master import simulate_ssp
from neurocosim.ssp import save_ssp, ssd_bytes

HOUR = 3600.0


@pytest.mark.parametrize("table, controller", all_tests() + list(VARIANT_TESTS))
def test_committed_ssd_is_what_the_generator_writes(table, controller, built_fmus):
    assert not built_fmus, built_fmus
    committed = (SSP_DIR / system_name(table, controller) / "SystemStructure.ssd").read_bytes()
    assert committed == ssd_bytes(closed_loop_system(table, controller)), \
        "ssp/ is stale: run `neurocosim make-ssps` and commit ssp/*/SystemStructure.ssd"


@pytest.fixture(scope="module")
def lab_runs(built_fmus, tmp_path_factory):
    assert not built_fmus, built_fmus
    out = tmp_path_factory.mktemp("closed")
    runs = {}
    for controller in CONTROLLERS:
        path = save_ssp(closed_loop_system("6.1", controller), out / f"{controller}.ssp",
                        resources=fmus_of("6.1", controller))
        runs[controller] = simulate_ssp(path, stop_time=30 * HOUR, step_size=60.0, output=[
            "column.xD", "column.xB", "controller.L", "controller.V", "controller.xD_op", "controller.xB_op",
            "disturbances.y[1]", "disturbances.y[2]", "disturbances.y[3]"])
    return runs


def test_open_loop_until_switch_on_then_control(lab_runs):
    for controller, r in lab_runs.items():
        before = r["time"] < 10 * HOUR
        assert np.all(r["controller.L"][before] == 0.26) and np.all(r["controller.V"][before] == 0.37)
        assert np.ptp(r["controller.L"][~before]) > 0.01               # the controller moves after 10 h
        # Table 6.1 servo steps tracked: 4 h after each change within 0.01 mf of the setpoint (drifts,
        # noise and the PI's slower settling included)
        for t_h, xd_sp, xb_sp in ((19, 0.91, 0.025), (24, 0.92, 0.035), (29, 0.93, 0.025)):
            k = int(t_h * 60)
            assert r["controller.xD_op"][k] == xd_sp and r["controller.xB_op"][k] == xb_sp
            assert abs(r["column.xD"][k] - xd_sp) < 1e-2, (controller, t_h)
            assert abs(r["column.xB"][k] - xb_sp) < 1e-2, (controller, t_h)


def test_both_controllers_see_the_same_disturbances(lab_runs):
    a, b = lab_runs["GMC_NN"], lab_runs["PI_FF"]
    for name in ("disturbances.y[1]", "disturbances.y[2]", "disturbances.y[3]"):
        np.testing.assert_array_equal(a[name], b[name])
    assert np.ptp(a["disturbances.y[1]"]) > 0                         # the drifts are on


@pytest.mark.parametrize("table, variant", [(t, v) for t, v in VARIANT_TESTS if v in VARIANTS])
def test_variants_differ_from_the_gmc_only_in_their_parameter(table, variant):
    """Fig. 6.3 (tauFFlag 0.283 h) and the ratio variant (F_ref = the nominal feed; high purity also
    logOffsetD, pinned though GMC_NN's default there is the same, and the full inverse, crossCoupling 1,
    where GMC_NN takes 0.75): the same system as the table's GMC_NN test but for those start values of the
    controller."""
    def controller_values(controller):
        c = next(e for e in closed_loop_system(table, controller).system.elements if e.name == "controller")
        return {q.name: q.value for q in c.parameter_bindings[0].parameter_set.parameters}

    plain, other = controller_values("GMC_NN"), controller_values(variant)
    expected = {"GMC_NN_compensated": {"tauFFlag": 0.283},
                "GMC_NN_ratio": {"F_ref": 0.35} if table == "6.1" else {"F_ref": 800.0, "logOffsetD": 0.002,
                                                                                      "crossCoupling": 1.0}}[variant]
    assert {k: other.pop(k) for k in expected if k in other} == expected
    assert not set(expected) & set(plain) and other == plain


@pytest.mark.parametrize("table", ["6.1", "6.2", "6.3", "6.4"])
def test_nn_mbc_tests_run_the_columns_own_nn_mbc_fmu(table):
    """NN_MBC (S1 §8.4.2) runs every table beside the two controllers, with its per-column FMU."""
    assert (table, "NN_MBC") in VARIANT_TESTS
    c = next(e for e in closed_loop_system(table, "NN_MBC").system.elements if e.name == "controller")
    assert c.source == f"resources/NN_MBC_{TABLE_COLUMN[table]}.fmu"


def test_unknown_variant_tests_are_refused():
    with pytest.raises(ValueError):
        closed_loop_system("6.2", "GMC_NN_compensated")
    with pytest.raises(ValueError):
        closed_loop_system("6.1", "GMC_NN_unknown")
