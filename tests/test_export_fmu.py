"""The line's FMU (webtension export fmu): validated and run by fmpy, compared with simulate.

Every output of the FMU is compared, sample by sample, with the column of the same name of
``webtension.sim.simulate`` on the same line, step, integrator, controller, speed step and
load-cell noise (the noise the simulator draws is fed to the FMU's noise input): 30 s of the
OSU and Fife lines must agree to 1e-6 relative. Input changes, parameter changes, reset and a
diverged run are checked through the FMI API. One FMU per configuration is compiled per
module.
"""

from __future__ import annotations

import math
import shutil
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from webtension._jit import njit  # noqa: E402
from webtension.control.registry import make_controller  # noqa: E402
from webtension.core.contract import TIME, ControllerKernel  # noqa: E402
from webtension.export.fmu import export_fmu  # noqa: E402
from webtension.sim import SimOptions, load_line, simulate  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

PI = {"osu": {"kp": 0.002, "ki": 0.05}, "fife": {"kp": 1e-4, "ki": 2e-3}}
IMC = {"kp": 0.002, "kimc": 0.0005, "frequency": 2.7}
DURATION = 30.0
SEED = 3


class Runner:
    """One instance of an FMU, driven step by step through fmpy's FMI wrappers."""

    def __init__(self, path: Path, name: str = "a") -> None:
        self.md = read_model_description(str(path))
        self.version = int(self.md.fmiVersion[0])
        self.dir = extract(str(path))
        cls = FMU3Slave if self.version == 3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.dir,
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu.instantiate()
        self.start()

    def start(self, **params: float) -> None:
        if self.version == 3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        if params:
            self.set(**params)
        self.fmu.exitInitializationMode()

    def set(self, **values: float) -> None:
        names, vals = list(values), list(values.values())
        refs = [self.vr[n.replace("__", ".")] for n in names]
        (self.fmu.setFloat64 if self.version == 3 else self.fmu.setReal)(refs, vals)

    def get(self, names: list[str]) -> list[float]:
        refs = [self.vr[n] for n in names]
        return (self.fmu.getFloat64 if self.version == 3 else self.fmu.getReal)(refs)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def sensor_noise(line: Any, count: int) -> np.ndarray:
    """The control load cell's noise as simulate draws it (seed SEED), one per sample."""
    lc = next(c for c in line.load_cells if c.name == line.control.sensor)
    return lc.noise * np.random.default_rng(SEED).standard_normal(count)


def speed_profile(v0: float, dt: float) -> tuple[tuple[float, float], ...]:
    return ((5.0, v0), (5.0 + dt, 1.05 * v0))


def profile_speed(profile: tuple[tuple[float, float], ...], t: float) -> float:
    """The line speed run_kernel applies at ``t`` (its formula, operation for operation)."""
    if t <= profile[0][0]:
        return profile[0][1]
    if t >= profile[-1][0]:
        return profile[-1][1]
    for r in range(len(profile) - 1):
        if profile[r][0] <= t < profile[r + 1][0]:
            frac = (t - profile[r][0]) / (profile[r + 1][0] - profile[r][0])
            return profile[r][1] + frac * (profile[r + 1][1] - profile[r][1])
    return profile[0][1]


def run(runner: Runner, columns: list[str], n: int, dt: float,
        inputs: Any = None, first: int = 0) -> np.ndarray:
    """Outputs at t = first dt, ... (n samples), ``inputs(k, t)`` set before each sample."""
    out = np.empty((n, len(columns)))
    for k in range(first, first + n):
        t = k * dt
        if inputs is not None:
            runner.set(**inputs(k, t))
        out[k - first] = runner.get(columns)
        runner.fmu.doStep(t, dt)
    return out


def assert_close(got: np.ndarray, want: np.ndarray, columns: list[str], rel: float = 1e-6
                 ) -> None:
    both = np.isfinite(got) & np.isfinite(want)
    worst = np.max(np.where(both, np.abs(got - want) / np.maximum(np.abs(want), 1e-12), 0.0))
    print(f"max relative difference {worst:.3g} over {got.shape[0]} samples x "
          f"{got.shape[1]} outputs; {int(np.all(got == want, axis=0).sum())} outputs equal "
          "bit for bit")
    bad = np.abs(got - want) > rel * np.maximum(np.abs(want), 1e-12)
    both_nan = np.isnan(got) & np.isnan(want)
    bad &= ~both_nan
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise AssertionError(f"{columns[j]} at sample {k}: FMU {got[k, j]!r}, simulate "
                             f"{want[k, j]!r} ({bad.sum()} samples differ)")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("fmu")
    out = {}
    for key, (line, version, ctrl) in {"osu3": ("osu", 3, True), "fife3": ("fife", 3, True),
                                       "osu2": ("osu", 2, True), "open3": ("osu", 3, False)
                                       }.items():
        out[key] = export_fmu(load_line(line), folder / f"{key}.fmu", fmi_version=version,
                              controller="pi" if ctrl else None,
                              options=PI[line] if ctrl else None).path
    out["imc3"] = export_fmu(load_line("osu"), folder / "imc3.fmu", controller="imc",
                             options=IMC).path
    return out


@pytest.mark.parametrize("key", ["osu3", "osu2", "open3", "imc3"])
def test_fmpy_validates_the_model_description(fmus: dict[str, Path], key: str) -> None:
    assert validate_fmu(str(fmus[key])) == []


def test_outputs_are_the_result_columns_with_units_and_structure(fmus: dict[str, Path]) -> None:
    line = load_line("osu")
    ctrl = make_controller("pi", sample_period=1e-3, **PI["osu"])
    columns = simulate(line, ctrl, duration=0.01).columns
    md = read_model_description(str(fmus["osu3"]))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == [*columns, "diverged"]
    units = {u.name for u in md.unitDefinitions}
    assert {"N", "m/s", "rad/s", "m", "N.m"} <= units
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["span6.tension_N"].unit == "N"
    assert by_name["passive.mass_kg"].variability == "fixed"
    assert by_name["controller.kp"].variability == "tunable"
    assert float(by_name["controller.kp"].start) == PI["osu"]["kp"]
    assert {"line.speed_setpoint_m_s", "control.reference_N",
            "control.measurement_noise_N"} <= {v.name for v in md.modelVariables
                                               if v.causality == "input"}
    assert len(md.outputs) == len(outputs)
    # the plant's state outputs do not depend on this instant's inputs
    deps = {u.variable.name: u.dependencies for u in md.outputs}
    assert deps["span6.tension_N"] == [] and deps["control.command_m_s"]
    with fmpy_zip(fmus["osu3"]) as names:
        assert "sources/buildDescription.xml" in names and "sources/model.c" in names


def fmpy_zip(path: Path) -> Any:
    import contextlib
    import zipfile

    @contextlib.contextmanager
    def names() -> Any:
        with zipfile.ZipFile(path) as z:
            yield z.namelist()

    return names()


def _sim_and_noise(line_name: str, dt: float, n: int) -> tuple[Any, Any, float]:
    line = load_line(line_name)
    ctrl = make_controller("pi", sample_period=line.control.sample_period, **PI[line_name])
    profile = speed_profile(line.settings.speed, dt)
    res = simulate(line, ctrl, duration=DURATION,
                   options=SimOptions(dt=dt, seed=SEED, speed_profile=profile))
    every = int(round(line.control.sample_period / dt))
    noise = sensor_noise(line, n // every + 2)
    return res, (profile, noise, every), line.settings.speed


@pytest.mark.parametrize("key", ["osu3", "fife3", "osu2"])
def test_30_s_with_a_speed_step_and_pi_match_simulate(fmus: dict[str, Path], key: str) -> None:
    line_name = key[:-1]
    dt = load_line(line_name).settings.dt
    n = int(round(DURATION / dt))
    res, (profile, noise, every), _ = _sim_and_noise(line_name, dt, n)
    runner = Runner(fmus[key])
    columns = list(res.columns)

    def inputs(k: int, t: float) -> dict[str, float]:
        return {"line__speed_setpoint_m_s": profile_speed(profile, t),
                "control__measurement_noise_N": float(noise[k // every])}

    got = run(runner, columns, n, dt, inputs)
    runner.close()
    assert res.data.shape == got.shape
    # the speed step moved the line: the comparison is not of two constants
    speed = res[f"{load_line(line_name).elements[0].name}.speed_m_s"]
    assert np.ptp(speed) > 0.01 * speed[0]
    assert_close(got, res.data, columns)


@njit
def _command_step(state: Any, params: Any, signals: Any) -> float:
    state[0] = 0.0
    return params[0] if signals[TIME] >= params[1] else 0.0


def test_an_input_changed_mid_run_acts_as_in_simulate(fmus: dict[str, Path]) -> None:
    """The loop's command as an input (no controller inside): a velocity step at 0.5 s."""
    line = load_line("osu")
    dt, n, when, value = line.settings.dt, 1500, 0.5, 2e-3
    kernel = ControllerKernel(step=_command_step, params=np.array([value, when]),
                              initial_state=np.zeros(1), sample_period=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(line, kernel, duration=n * dt, options=SimOptions(dt=dt, seed=SEED))
    noise = sensor_noise(line, n + 2)
    runner = Runner(fmus["open3"])
    columns = list(res.columns)
    got = run(runner, columns, n, dt, lambda k, t: {
        "active__velocity_cmd_m_s": value if t >= when else 0.0,
        "control__measurement_noise_N": noise[k]})
    runner.close()
    moved = res["active.position_ref_m"]
    assert moved[-1] > 0.5 * value * (n * dt - when)
    assert_close(got, res.data, columns)


def test_parameters_fixed_before_start_and_tunable_during_the_run(fmus: dict[str, Path]) -> None:
    line = load_line("osu")
    dt, n = line.settings.dt, 800
    kp = 2.5 * PI["osu"]["kp"]
    ctrl = make_controller("pi", sample_period=1e-3, kp=kp, ki=PI["osu"]["ki"])
    res = simulate(line, ctrl, duration=n * dt, options=SimOptions(dt=dt, seed=SEED))
    noise = sensor_noise(line, n + 202)
    columns = list(res.columns)
    runner = Runner(fmus["osu3"])
    runner.fmu.reset()
    runner.start(controller__kp=kp)
    got = run(runner, columns, n, dt, lambda k, t: {"control__measurement_noise_N": noise[k]})
    assert_close(got, res.data, columns)
    # a fixed parameter after initialization is refused through the API, not ignored
    with pytest.raises(Exception, match="status 3"):
        runner.set(passive__mass_kg=4.0)
    # a tunable one is taken between steps: the run departs from the unchanged one
    runner.set(controller__kp=0.0)
    later = run(runner, ["control.command_m_s"], 200, dt,
                lambda k, t: {"control__measurement_noise_N": noise[k]}, first=n)
    runner.close()
    baseline = simulate(line, ctrl, duration=(n + 200) * dt,
                        options=SimOptions(dt=dt, seed=SEED))["control.command_m_s"][n:]
    assert np.max(np.abs(later[:, 0] - baseline)) > 1e-6


def test_reset_runs_the_same_trajectory_again(fmus: dict[str, Path]) -> None:
    runner = Runner(fmus["osu3"])
    columns = ["span6.tension_N", "active.position_m", "control.command_m_s"]

    def inputs(k: int, t: float) -> dict[str, float]:
        return {"control__reference_N": 40.0 if t > 0.1 else 36.5}

    first = run(runner, columns, 500, 1e-3, inputs)
    runner.fmu.reset()
    runner.start()
    second = run(runner, columns, 500, 1e-3, inputs)
    runner.close()
    assert np.ptp(first[:, 0]) > 0.5  # the reference step moved the tension
    assert np.array_equal(first, second)


@pytest.mark.parametrize("key", ["osu3", "osu2"])
def test_a_diverged_run_reports_an_error_status_and_the_host_survives(
        fmus: dict[str, Path], key: str) -> None:
    from fmpy.fmi1 import FMICallException

    runner = Runner(fmus[key])
    runner.fmu.reset()
    runner.start(line__max_tension_N=37.0)
    dt, failed_at = 1e-3, None
    for k in range(2000):
        runner.set(control__reference_N=60.0)
        try:
            runner.fmu.doStep(k * dt, dt)
        except FMICallException as exc:
            failed_at = k
            assert exc.status == 3  # fmi3Error and fmi2Error are both 3
            break
    assert failed_at is not None and failed_at > 0
    assert runner.get(["diverged"]) == [1.0]
    assert math.isnan(runner.get(["span6.tension_N"])[0])
    with pytest.raises(FMICallException):  # it stays failed: no step past the divergence
        runner.fmu.doStep((failed_at + 1) * dt, dt)
    runner.fmu.reset()  # and can start over
    runner.start()
    runner.fmu.doStep(0.0, dt)
    assert runner.get(["diverged"]) == [0.0]
    runner.close()


def test_a_non_finite_input_diverges_with_error_not_a_crash(fmus: dict[str, Path]) -> None:
    from fmpy.fmi1 import FMICallException

    runner = Runner(fmus["open3"])
    runner.set(master__speed_trim_m_s=math.nan)
    with pytest.raises(FMICallException):
        for k in range(10):
            runner.fmu.doStep(k * 1e-3, 1e-3)
    assert runner.get(["diverged"]) == [1.0]
    runner.close()


def test_a_communication_step_off_the_model_step_is_refused(fmus: dict[str, Path]) -> None:
    from fmpy.fmi1 import FMICallException

    runner = Runner(fmus["osu3"])
    with pytest.raises(FMICallException):
        runner.fmu.doStep(0.0, 1.5e-3)
    runner.fmu.doStep(0.0, 5e-3)  # five model steps in one communication step
    assert runner.get(["time"]) == [pytest.approx(5e-3, abs=1e-15)]
    runner.close()


def test_fmpy_simulate_fmu_runs_both_versions(fmus: dict[str, Path]) -> None:
    for key in ("osu3", "osu2"):
        result = fmpy.simulate_fmu(str(fmus[key]), stop_time=0.2)
        assert result["span6.tension_N"][-1] == pytest.approx(36.5, rel=0.05)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy compile needs CMake")
@pytest.mark.parametrize("key", ["osu3", "osu2"])
def test_the_sources_alone_build_with_fmpy_compile_and_run_the_same(
        fmus: dict[str, Path], key: str, tmp_path: Path) -> None:
    """What a Windows or macOS user does (docs/fmu-export.md), here on Linux."""
    import zipfile

    from fmpy.build import build_platform_binary

    source_only = tmp_path / "source.fmu"
    with zipfile.ZipFile(fmus[key]) as z, zipfile.ZipFile(source_only, "w") as out:
        for item in z.infolist():
            if not item.filename.startswith("binaries/"):
                out.writestr(item, z.read(item))
    unzipped = tmp_path / "unzipped"
    with zipfile.ZipFile(source_only) as z:
        z.extractall(unzipped)
    build_platform_binary(unzipped)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as out:
        for path in unzipped.rglob("*"):
            if path.is_file():
                out.write(path, path.relative_to(unzipped).as_posix())
    columns = ["span6.tension_N", "active.position_m", "control.command_m_s"]
    runs = []
    for path in (fmus[key], rebuilt):
        runner = Runner(path)
        runs.append(run(runner, columns, 300, 1e-3,
                        lambda k, t: {"control__reference_N": 38.0}))
        runner.close()
    assert np.ptp(runs[0][:, 0]) > 0.1
    assert_close(runs[1], runs[0], columns)


def test_the_imc_with_its_safeguards_inside_matches_simulate(fmus: dict[str, Path]) -> None:
    """imc_step calls the shared safeguards (control/robust.py): all translated."""
    line = load_line("osu")
    dt, n = line.settings.dt, 5000
    ctrl = make_controller("imc", sample_period=1e-3, **IMC)
    res = simulate(line, ctrl, duration=n * dt, options=SimOptions(dt=dt, seed=SEED))
    noise = sensor_noise(line, n + 2)
    runner = Runner(fmus["imc3"])
    columns = list(res.columns)
    got = run(runner, columns, n, dt, lambda k, t: {"control__measurement_noise_N": noise[k]})
    runner.close()
    assert np.ptp(res["control.command_m_s"]) > 0
    assert_close(got, res.data, columns)
    md = read_model_description(str(fmus["imc3"]))
    names = {v.name: v.variability for v in md.modelVariables if v.causality == "parameter"}
    # kp is stored as given (tunable); kimc and frequency enter as K sin(wT), cos(wT): fixed
    assert names["controller.kp"] == "tunable" and "controller.frequency" not in names


def test_the_disturbances_of_the_line_file_follow_into_the_fmu(
        tmp_path: Path) -> None:
    """Speed ripple, seeded drift and hashed tension noise (sim/disturbances.py) are read by
    the stage kernels: translated with them, 10 s of OSU with them all match simulate."""
    from webtension.sim.line import builtin_line_path

    text = builtin_line_path("osu").read_text(encoding="utf-8")
    text = text.replace('torque_limit = "20 N*m"\n', 'torque_limit = "20 N*m"\n'
                        'drift = "2 mm/s"\ndrift_time = "5 s"\n[[element.drive.ripple]]\n'
                        'frequency = "12 Hz"\namplitude = "0.5 mm/s"\n', 1)
    text = text.replace("[control]", '[disturbance]\nseed = 11\ntension_noise = "0.2 N"\n\n'
                        "[control]")
    path = tmp_path / "disturbed.toml"
    path.write_text(text, encoding="utf-8")
    line = load_line(str(path))
    dt, n = line.settings.dt, 10000
    fmu = export_fmu(line, tmp_path / "disturbed.fmu", controller="pi", options=PI["osu"]).path
    ctrl = make_controller("pi", sample_period=1e-3, **PI["osu"])
    res = simulate(line, ctrl, duration=n * dt, options=SimOptions(dt=dt, seed=SEED))
    plain = simulate(load_line("osu"), ctrl, duration=n * dt,
                     options=SimOptions(dt=dt, seed=SEED))
    assert np.max(np.abs(res["span1.tension_N"] - plain["span1.tension_N"])) > 0.05
    noise = sensor_noise(line, n + 2)
    runner = Runner(fmu)
    columns = list(res.columns)
    got = run(runner, columns, n, dt, lambda k, t: {"control__measurement_noise_N": noise[k]})
    runner.close()
    assert_close(got, res.data, columns)


def test_a_plant_step_below_the_sample_period_holds_the_command(tmp_path: Path) -> None:
    """--step 0.5 ms under the 1 ms controller: two plant steps per sample, as in simulate."""
    line = load_line("osu")
    dt, n, every = 5e-4, 2000, 2
    fmu = export_fmu(line, tmp_path / "half.fmu", controller="pi", options=PI["osu"],
                     step=dt).path
    ctrl = make_controller("pi", sample_period=1e-3, **PI["osu"])
    res = simulate(line, ctrl, duration=n * dt,
                   options=SimOptions(dt=dt, seed=SEED, record_every=1))
    noise = sensor_noise(line, n // every + 2)
    runner = Runner(fmu)
    assert float(read_model_description(str(fmu)).defaultExperiment.stepSize) == dt
    columns = list(res.columns)
    got = run(runner, columns, n, dt,
              lambda k, t: {"control__measurement_noise_N": noise[k // every]})
    runner.close()
    assert_close(got, res.data, columns)


@pytest.mark.parametrize("key", ["osu3", "osu2"])
def test_a_null_instance_is_an_error_not_a_crash(fmus: dict[str, Path], key: str,
                                                 tmp_path: Path) -> None:
    import ctypes
    import zipfile

    version = 3 if key.endswith("3") else 2
    with zipfile.ZipFile(fmus[key]) as z:
        z.extractall(tmp_path)
    plat = "x86_64-linux" if version == 3 else "linux64"
    lib = ctypes.CDLL(str(tmp_path / "binaries" / plat / "osu.so"))
    prefix = f"fmi{version}"
    for name in ("DoStep", "Reset", "Terminate", "ExitInitializationMode",
                 "SetupExperiment" if version == 2 else "EnterStepMode"):
        func = getattr(lib, prefix + name)
        func.restype = ctypes.c_int
        args: list[Any] = [None]
        if name == "DoStep":
            args += [ctypes.c_double(0.0), ctypes.c_double(1e-3), 0]
            args += [None] * 4 if version == 3 else []
        elif name == "SetupExperiment":
            args += [0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(1.0)]
        assert func(*args) == 3, name  # fmi3Error / fmi2Error
