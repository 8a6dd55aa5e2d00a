"""Both FMUs through FMPy's ctypes layer: validation, a hand-computed steady state, every
error path of the export layer (status and log message, host never crashes), and the
controller's FMU-level behaviour (bumpless start, saturation, step-size independence)."""

import math
import shutil
from ctypes import byref, c_double

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
)
from fmpy.validation import validate_fmu

G0 = 9.80665
# docs/model.md §4 defaults
K_U = 0.01 * G0
C = 3.5e-3 * G0
B = 5.0e-5 * G0
R_U0, R_R0 = 0.035, 0.0125
T_REF = 0.5 * G0


class Host:
    """One FMU instance with a logger that records (status, category, message)."""

    def __init__(self, path, name="inst", guid=None, logging_on=False, instantiate=True):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log = []

        def logger(env, instance, status, category, message):
            self.log.append((status, category.decode(), message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(
            guid=guid or self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        if instantiate:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def close(self):
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)

    def errors(self):
        return [m for s, c, m in self.log if s >= 3]

    def init(self, reals=None, ints=None, bools=None, inputs=None):
        self.fmu.setupExperiment(startTime=0.0)
        for name, x in (reals or {}).items():
            self.fmu.setReal([self.vr[name]], [x])
        for name, x in (ints or {}).items():
            self.fmu.setInteger([self.vr[name]], [x])
        for name, x in (bools or {}).items():
            self.fmu.setBoolean([self.vr[name]], [x])
        self.fmu.enterInitializationMode()
        for name, x in (inputs or {}).items():
            self.fmu.setReal([self.vr[name]], [x])
        self.fmu.exitInitializationMode()

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, **values):
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def expect_error(self, fn, *args, words=()):
        """fn(*args) must fail with fmi2Error and log an error message containing `words`."""
        n = len(self.log)
        with pytest.raises(FMICallException) as e:
            fn(*args)
        assert e.value.status == 3, f"expected fmi2Error, got {e.value.status}"
        new = [m for s, c, m in self.log[n:] if s == 3]
        assert new, "fmi2Error without a log message"
        for w in words:
            assert any(w in m for m in new), f"{w!r} not in {new}"
        return new


@pytest.fixture
def plant(plant_fmu):
    h = Host(plant_fmu)
    yield h
    h.close()


@pytest.fixture
def ctrl(controller_fmu):
    h = Host(controller_fmu)
    yield h
    h.close()


def test_fmpy_validate_reports_nothing(plant_fmu, controller_fmu):
    assert validate_fmu(plant_fmu) == []
    assert validate_fmu(controller_fmu) == []


def test_simulate_fmu_reproduces_a_hand_computed_steady_state(plant_fmu):
    # Web detached, constant unwind voltage: -K_u u_u = C + b w  =>  w = (2 K_u - C) / b.
    u_u = -2.0
    expect = (-K_U * u_u - C) / B
    res = simulate_fmu(
        plant_fmu,
        stop_time=30.0,
        output_interval=0.01,
        start_values={"web_attached": False},
        input=np.array([(0.0, u_u, 0.0)], dtype=[("time", "f8"), ("u_u", "f8"), ("u_r", "f8")]),
        output=["omega_u", "tension"],
    )
    assert res["omega_u"][-1] == pytest.approx(expect, rel=1e-6)
    assert np.all(res["tension"] == 0.0)
    # first-order spin-up with tau = J_u(R_u0)/b_u = 1.5 s: 63 % at 1.5 s
    i = np.searchsorted(res["time"], 1.5)
    assert res["omega_u"][i] / expect == pytest.approx(1 - math.exp(-1), abs=0.01)


def test_stuck_plant_is_a_steady_state_under_simulate_fmu(plant_fmu):
    t0 = 5.0
    u_u = (R_U0 * t0 - 0.5 * C) / K_U
    u_r = (R_R0 * t0 + 0.5 * C) / K_U
    res = simulate_fmu(
        plant_fmu,
        stop_time=1.0,
        output_interval=0.002,
        start_values={"tension_0": t0},
        input=np.array([(0.0, u_u, u_r)], dtype=[("time", "f8"), ("u_u", "f8"), ("u_r", "f8")]),
        output=["tension", "omega_u", "omega_r"],
    )
    assert np.all(res["tension"] == t0)
    assert np.all(res["omega_u"] == 0.0) and np.all(res["omega_r"] == 0.0)


def _stuck_readings(plant_fmu, n, **params):
    """Load-cell readings of a stuck plant (true tension constant 5 N), one per 1 ms step."""
    t0 = 5.0
    h = Host(plant_fmu)
    try:
        hold = {"u_u": (R_U0 * t0 - 0.5 * C) / K_U, "u_r": (R_R0 * t0 + 0.5 * C) / K_U}
        ints = {k: v for k, v in params.items() if k == "noise_seed"}
        reals = {k: v for k, v in params.items() if k != "noise_seed"}
        h.init(reals={"tension_0": t0, **reals}, ints=ints, inputs=hold)
        out = []
        for k in range(n):
            h.fmu.doStep(k * 1e-3, 1e-3)
            out.append(h.get("tension")[0])
        return np.array(out) - t0
    finally:
        h.close()


def test_load_cell_noise_has_the_set_spread_and_is_reproducible(plant_fmu):
    assert np.all(_stuck_readings(plant_fmu, 200) == 0.0)  # off by default
    n, sd = 4000, 0.05
    a = _stuck_readings(plant_fmu, n, noise_lc=sd, noise_seed=7)
    assert np.std(a) == pytest.approx(sd, rel=0.05)
    assert abs(np.mean(a)) < 4 * sd / math.sqrt(n)
    assert abs(np.corrcoef(a[:-1], a[1:])[0, 1]) < 4 / math.sqrt(n)  # white: one draw per step
    assert np.array_equal(a, _stuck_readings(plant_fmu, n, noise_lc=sd, noise_seed=7))
    assert not np.array_equal(a, _stuck_readings(plant_fmu, n, noise_lc=sd, noise_seed=8))


# ---- error paths ------------------------------------------------------------------------


def test_calls_in_the_wrong_state(plant):
    f = plant.fmu
    plant.expect_error(f.doStep, 0.0, 1e-3, words=("fmi2DoStep", "Instantiated"))
    plant.expect_error(f.exitInitializationMode, words=("fmi2ExitInitializationMode", "Instantiated"))
    plant.expect_error(f.getReal, [plant.vr["tension"]], words=("fmi2GetReal", "Instantiated"))
    plant.init()
    plant.expect_error(f.enterInitializationMode, words=("StepComplete",))
    plant.expect_error(f.setupExperiment, None, 0.0, words=("fmi2SetupExperiment",))
    f.terminate()
    plant.expect_error(f.doStep, 0.0, 1e-3, words=("Terminated",))
    # reset brings it back to a usable, freshly instantiated instance
    f.reset()
    hold = {"u_u": R_U0 * 3.0 / K_U, "u_r": R_R0 * 3.0 / K_U}  # torques balance the tension: stuck
    plant.init(reals={"tension_0": 3.0}, inputs=hold)
    f.doStep(0.0, 1e-3)
    assert plant.get("tension")[0] == 3.0


def test_unknown_or_mistyped_value_references(plant):
    plant.init()
    plant.expect_error(plant.fmu.getReal, [999], words=("unknown value reference 999",))
    plant.expect_error(plant.fmu.getInteger, [plant.vr["tension"]], words=("Real variable", "tension"))
    plant.expect_error(plant.fmu.setBoolean, [plant.vr["u_u"]], [True], words=("not a Boolean",))
    plant.expect_error(plant.fmu.getString, [0], words=("not a String",))


def test_non_settable_variables(plant):
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.enterInitializationMode()
    plant.expect_error(plant.fmu.setReal, [plant.vr["tension"]], [1.0], words=('"tension"', "output"))
    plant.fmu.exitInitializationMode()
    plant.expect_error(plant.fmu.setReal, [plant.vr["L"]], [0.5], words=('"L"', "fixed", "StepComplete"))
    # inputs stay settable
    plant.set(u_u=0.1)


def test_nan_and_infinite_values_are_rejected_and_change_nothing(plant):
    plant.init(reals={"tension_0": 4.0}, inputs={"u_r": 0.4})
    plant.expect_error(plant.fmu.setReal, [plant.vr["u_u"]], [float("nan")], words=('"u_u"', "not a finite number"))
    plant.expect_error(plant.fmu.setReal, [plant.vr["u_r"], plant.vr["u_u"]], [1.0, float("inf")], words=('"u_u"',))
    # the rejected call left u_r unchanged (all-or-nothing)
    assert plant.fmu.getReal([plant.vr["u_r"]])[0] == 0.4


def test_bad_parameter_fails_exit_initialization_with_name_and_bound(plant):
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.setReal([plant.vr["R_u0"]], [0.01])  # below the core radius 0.0125 m
    plant.fmu.enterInitializationMode()
    msgs = plant.expect_error(plant.fmu.exitInitializationMode, words=("R_u0", "R_core"))
    assert any("0.0125" in m for m in msgs)
    plant.expect_error(plant.fmu.setReal, [plant.vr["K"]], [-1.0], words=('"K"', "below its minimum"))


def test_bad_steps(plant):
    plant.init()
    plant.expect_error(plant.fmu.doStep, 0.0, 0.0, words=("communicationStepSize",))
    plant.expect_error(plant.fmu.doStep, 0.0, -1e-3, words=("communicationStepSize",))
    plant.expect_error(plant.fmu.doStep, 0.5, 1e-3, words=("currentCommunicationPoint",))
    plant.fmu.doStep(0.0, 1e-3)  # still usable


def test_huge_steps_are_refused_at_once_instead_of_hanging_the_host(plant, ctrl):
    plant.init()
    plant.expect_error(plant.fmu.doStep, 0.0, 1e6, words=("sub-steps", "split the step"))
    plant.fmu.doStep(0.0, 1e-3)  # refused steps leave the instance usable
    ctrl.init(inputs=REST)
    ctrl.expect_error(ctrl.fmu.doStep, 0.0, 1e6, words=("samples", "split the step"))


def test_controller_takes_any_step_and_holds_its_outputs_between_samples(controller_fmu):
    """0.3 ms steps (not a divisor of T_s = 1 ms) from t = 2 s with inputs that change at every
    communication point: a sample strictly inside a step runs with the inputs set at the step's
    start, a sample at a communication point with the inputs set there, and the outputs change
    only at sample instants. Checked bit for bit against stepping on the sample grid with the
    inputs each sample saw."""
    a, b = Host(controller_fmu), Host(controller_fmu)
    names = ("u_u", "u_r", "tension_est", "v_ref")

    def inputs(i):
        return REST | {"omega_u": 3.0 + i, "omega_r": 8.0 + 0.5 * i, "theta_u": 1.0 + 0.1 * i}

    try:
        for h in (a, b):
            h.init(inputs=REST)
            h.set(**REST)
            h.fmu.doStep(0.0, 2.0)  # to the ramp's start, on the grid
        t, seen = 2.0, []
        for i in range(10):  # points 2.0000, 2.0003, ..., 2.0027, then 2.0030 (floating sums)
            a.set(**inputs(i))
            seen.append(a.get(*names))
            a.fmu.doStep(t, 0.3e-3)
            t += 0.3e-3
        a.set(**inputs(10))
        # samples: 2.000 at point 0, 2.001 inside the step from point 3, 2.002 inside the step
        # from point 6; point 10 coincides with sample 2.003 (within the tolerance)
        for k, i in enumerate((0, 3, 6)):
            b.set(**inputs(i))
            b.fmu.doStep(2.0 + k * 1e-3, 1e-3)
        b.set(**inputs(10))
        assert a.get(*names) == b.get(*names)  # bit for bit
        # held between samples: points 1-3 show sample 0, points 4-6 sample 1, points 7-9 sample 2
        for group in ((1, 2, 3), (4, 5, 6), (7, 8, 9)):
            assert seen[group[0]] == seen[group[1]] == seen[group[2]]
        assert seen[3] != seen[4] and seen[6] != seen[7]
    finally:
        a.close()
        b.close()


def test_controller_step_of_a_floating_point_sliver_ends_on_the_sample(ctrl):
    """A master that sums its steps reaches 9.999999999999897 and asks for 1.03e-13 s: fmi2OK,
    and the sample at 10.0 is run exactly once (no extra, none missing)."""
    ctrl.init(inputs=REST)
    t = 0.0
    for _ in range(10000):
        ctrl.fmu.doStep(t, 1e-3)
        t += 1e-3
    assert t != 10.0 and abs(t - 10.0) < 1e-9
    ctrl.fmu.doStep(t, 10.0 - t)
    ctrl.fmu.doStep(10.0, 1e-3)
    assert ctrl.get("v_ref")[0] == pytest.approx(3.5)


def test_controller_refuses_zero_and_negative_steps(ctrl):
    ctrl.init(inputs=REST)
    ctrl.expect_error(ctrl.fmu.doStep, 0.0, 0.0, words=("communicationStepSize",))
    ctrl.expect_error(ctrl.fmu.doStep, 0.0, -1e-3, words=("communicationStepSize",))
    ctrl.fmu.doStep(0.0, 0.3e-3)  # any positive step is fine, the instance is unchanged by the refusals


def test_status_queries_follow_the_state_machine(plant):
    out = c_double()
    plant.expect_error(plant.fmu.fmi2GetRealStatus, plant.fmu.component, 2, byref(out), words=("Instantiated",))


def test_stop_time_is_enforced(plant):
    plant.fmu.setupExperiment(startTime=0.0, stopTime=0.01)
    plant.fmu.enterInitializationMode()
    plant.fmu.exitInitializationMode()
    plant.fmu.doStep(0.0, 0.01)
    plant.expect_error(plant.fmu.doStep, 0.01, 0.01, words=("stopTime",))


def test_wrong_guid_gives_null_with_a_log_line(plant_fmu):
    h = Host(plant_fmu, guid="{00000000-0000-0000-0000-000000000000}", instantiate=False)
    with pytest.raises(Exception, match="Failed to instantiate"):
        h.fmu.instantiate(callbacks=h.callbacks)
    assert any("GUID {00000000-0000-0000-0000-000000000000} does not match" in m for m in h.errors()), h.log
    shutil.rmtree(h.dir, ignore_errors=True)


def test_wrong_fmu_type_gives_null(plant_fmu):
    h = Host(plant_fmu)
    try:
        comp = h.fmu.fmi2Instantiate(b"me", 0, h.md.guid.encode(), b"", byref(h.callbacks), 0, 0)
        assert not comp
        assert any("fmi2CoSimulation" in m for m in h.errors())
    finally:
        h.close()


def test_null_arrays_and_null_instance(plant):
    plant.init()
    plant.expect_error(plant.fmu.fmi2GetReal, plant.fmu.component, None, 2, None, words=("NULL",))
    # n = 0 with NULL arrays is legal
    assert plant.fmu.fmi2GetReal(plant.fmu.component, None, 0, None) == 0
    # a NULL instance is an error, not a crash
    with pytest.raises(FMICallException) as e:
        plant.fmu.fmi2DoStep(None, 0.0, 1e-3, 1)
    assert e.value.status == 3


def test_unsupported_functions_and_debug_categories(plant):
    plant.init()
    out = c_double()
    assert plant.fmu.fmi2GetRealStatus(plant.fmu.component, 2, byref(out)) == 0  # last successful time
    assert out.value == 0.0
    plant.expect_error(plant.fmu.fmi2CancelStep, plant.fmu.component, words=("fmi2CancelStep", "not supported"))
    plant.expect_error(plant.fmu.setDebugLogging, True, ["noSuchCategory"], words=("noSuchCategory",))
    plant.fmu.setDebugLogging(True, ["logEvents"])


def test_events_are_logged_only_when_enabled(plant_fmu):
    h = Host(plant_fmu, logging_on=True)
    try:
        h.init(bools={"web_attached": False}, inputs={"u_u": -1.0})
        h.fmu.doStep(0.0, 1e-3)
        events = [m for s, c, m in h.log if c == "logEvents"]
        assert any("breaks away" in m for m in events), h.log
        n = len(h.log)
        h.fmu.setDebugLogging(False, [])
        h.set(u_u=0.0)
        for i in range(1, 4000):
            h.fmu.doStep(i * 1e-3, 1e-3)
        assert not [m for s, c, m in h.log[n:] if c == "logEvents"]
    finally:
        h.close()


def test_corrupt_serialized_state_is_rejected(plant):
    plant.init(reals={"tension_0": 4.0}, inputs={"u_u": 1.6, "u_r": 1.5})
    plant.fmu.doStep(0.0, 0.1)
    s = plant.fmu.getFMUstate()
    data = bytearray(plant.fmu.serializeFMUstate(s))
    data[-2] ^= 0xFF
    plant.expect_error(plant.fmu.deSerializeFMUstate, bytes(data), words=("checksum",))
    plant.expect_error(plant.fmu.deSerializeFMUstate, bytes(data[:20]), words=("truncated",))
    # a pointer that is not one of ours
    bogus = fmi2FMUstate(12345)
    plant.expect_error(plant.fmu.setFMUstate, bogus, words=("not a state of this instance",))
    plant.fmu.freeFMUstate(s)


def test_tampered_state_with_a_valid_checksum_is_not_trusted(ctrl):
    """A buffer whose checksum was recomputed after setting sample_period to 0 (which would make
    doStep loop forever) is rejected by the model's own validation."""
    import struct
    import zlib

    ctrl.init(inputs=REST)
    ctrl.fmu.doStep(0.0, 0.01)
    data = bytes(ctrl.fmu.serializeFMUstate(ctrl.fmu.getFMUstate()))
    gl = struct.unpack_from("<I", data, 8)[0]
    head = 8 + 4 + gl
    n = struct.unpack_from("<Q", data, head)[0]
    payload = data[head + 12 :]
    assert len(payload) == n
    tampered = payload.replace(struct.pack("<d", 1e-3), struct.pack("<d", 0.0))
    assert tampered != payload
    forged = data[:head] + struct.pack("<QI", len(tampered), zlib.crc32(tampered)) + tampered
    ctrl.expect_error(ctrl.fmu.deSerializeFMUstate, forged, words=("sample_period",))


def test_state_of_the_other_fmu_is_rejected(plant_fmu, controller_fmu):
    a, b = Host(plant_fmu), Host(controller_fmu)
    try:
        a.init()
        b.init()
        data = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
        a.expect_error(a.fmu.deSerializeFMUstate, data, words=("another FMU",))
    finally:
        a.close()
        b.close()


def test_core_limit_is_an_fmi2Error_not_a_negative_radius(plant_fmu):
    h = Host(plant_fmu)
    try:
        # a nearly empty unwind roll, spun fast without web
        h.init(reals={"R_u0": 0.0126}, bools={"web_attached": True}, inputs={"u_u": 0.0, "u_r": 3.0})
        t, failed = 0.0, None
        for _i in range(20000):
            try:
                h.fmu.doStep(t, 1e-3)
            except FMICallException as e:
                failed = e
                break
            t += 1e-3
            assert h.get("R_u")[0] > 0.0125
        assert failed is not None and failed.status == 3
        assert any("core" in m for m in h.errors())
    finally:
        h.close()


# ---- controller at the FMU level -------------------------------------------------------

REST = dict(omega_u=0.0, omega_r=0.0, theta_u=0.0, theta_r=0.0, tension_meas=T_REF + C / R_U0, tension_ref=T_REF)


def test_controller_bumpless_start(ctrl):
    ctrl.init(inputs=REST)
    u0 = ctrl.get("u_u", "u_r", "tension_est")
    assert u0[0] == pytest.approx((R_U0 * T_REF - C) / K_U, rel=1e-12)  # (R_u0 t_ref - C^)/K_u
    assert u0[1] == pytest.approx(R_R0 * REST["tension_meas"] / K_U, rel=1e-12)
    assert u0[2] == pytest.approx(T_REF, rel=1e-12)
    for k in range(1500):  # the rest inputs stay a steady state up to the ramp at 2 s
        ctrl.set(**REST)
        ctrl.fmu.doStep(k * 1e-3, 1e-3)
        assert ctrl.get("u_u", "u_r", "tension_est") == pytest.approx(u0, rel=1e-12)


def test_controller_saturates_with_anti_windup(ctrl):
    ctrl.init(ints={"feedback": 3}, inputs=REST | {"tension_meas": T_REF})
    # load cell reads 0: the tension error of ~4.9 N drives u_u to its 10 V limit ...
    low = REST | {"tension_meas": 0.0}
    t = 0.0
    for _ in range(5000):
        ctrl.set(**low)
        ctrl.fmu.doStep(t, 1e-3)
        t += 1e-3
        assert abs(ctrl.get("u_u")[0]) <= 10.0
    assert ctrl.get("u_u")[0] == 10.0
    # ... and, the integrator not having wound up, it leaves the limit at once when the error reverses
    high = REST | {"tension_meas": 2 * T_REF}
    ctrl.set(**high)
    ctrl.fmu.doStep(t, 1e-3)
    assert ctrl.get("u_u")[0] < 10.0 - 0.04413 * T_REF * 0.9


def test_controller_one_step_of_ten_samples_equals_ten_steps(controller_fmu):
    a, b = Host(controller_fmu), Host(controller_fmu)
    try:
        for h in (a, b):
            h.init(inputs=REST)
        inputs = REST | {"omega_u": 3.0, "omega_r": 8.0, "theta_u": 1.0, "tension_meas": 5.5}
        t = 1.995
        for h in (a, b):  # march both to just before the ramp with rest inputs
            h.set(**REST)
            h.fmu.doStep(0.0, t)
            h.set(**inputs)
        a.fmu.doStep(t, 10e-3)
        for k in range(10):
            b.fmu.doStep(t + k * 1e-3, 1e-3)
        names = ("u_u", "u_r", "tension_est", "R_u_est", "R_r_est", "v_ref")
        assert a.get(*names) == b.get(*names)  # bit for bit
    finally:
        a.close()
        b.close()


def test_tunable_parameters_are_set_between_steps_and_validated(ctrl, plant):
    ctrl.init(inputs=REST)
    ctrl.fmu.doStep(0.0, 1e-3)
    ctrl.fmu.setReal([ctrl.vr["K_pt"]], [0.05])  # tunable: accepted in StepComplete
    assert ctrl.get("K_pt")[0] == 0.05
    # a filter made unstable (T_s = 1 ms > 2 T_f) is refused and nothing changes
    ctrl.expect_error(ctrl.fmu.setReal, [ctrl.vr["T_f"], ctrl.vr["K_pt"]], [4e-4, 0.06], words=("T_f", "unstable"))
    assert ctrl.get("T_f", "K_pt") == [0.015, 0.05]
    ctrl.expect_error(ctrl.fmu.setReal, [ctrl.vr["sample_period"]], [2e-3], words=('"sample_period"', "fixed"))
    plant.init()
    plant.fmu.doStep(0.0, 1e-3)
    plant.fmu.setReal([plant.vr["b_u"]], [1e-3])
    plant.expect_error(plant.fmu.setReal, [plant.vr["C_u"]], [1.0], words=("C_su", "C_u"))


def test_controller_rejects_bad_parameters_and_inputs(ctrl):
    ctrl.expect_error(ctrl.fmu.setInteger, [ctrl.vr["feedback"]], [4], words=('"feedback"', "maximum 3"))
    ctrl.fmu.setupExperiment(startTime=0.0)
    ctrl.fmu.setReal([ctrl.vr["sample_period"]], [0.0])
    ctrl.fmu.enterInitializationMode()
    ctrl.expect_error(ctrl.fmu.exitInitializationMode, words=("sample_period",))
    ctrl.fmu.setReal([ctrl.vr["sample_period"]], [1e-3])
    ctrl.fmu.exitInitializationMode()
    ctrl.expect_error(ctrl.fmu.setReal, [ctrl.vr["omega_u"]], [float("nan")], words=('"omega_u"', "finite"))
