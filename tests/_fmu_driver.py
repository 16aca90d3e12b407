"""Building, compiling and driving gearsym's source FMUs, shared by the FMU tests.

:func:`compile_fmu` extracts a source FMU and builds its shared library with the C compiler
and fmpy's FMI headers. :func:`drive_me` is a model-exchange importer written for the
comparison with :func:`gearsym.numeric.simulate.simulate`: the same integrator (DOP853), the
same tolerances, the same state vector (the four states plus the five quadratures, whose
derivatives it computes from the FMU's outputs, so that the error norm, and with it every step,
is the one the forward simulation takes), inputs evaluated inside each segment as the
simulation does, segments restarted at the input breaks and at every state event (event
indicators crossing zero downward; the FMU's event update decides the new modes).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

CC = shutil.which("cc") or shutil.which("gcc")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-shared", "-fPIC"]


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_fmu(fmu: Path, where: Path) -> Path:
    """Extract ``fmu`` under ``where`` and compile its sources into its binaries folder
    (x86_64-linux for FMI 3.0, linux64 for FMI 2.0)."""
    from fmpy import read_model_description

    d = where / fmu.stem
    if d.exists():
        shutil.rmtree(d)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    md = read_model_description(d)
    ident = (md.modelExchange or md.coSimulation).modelIdentifier
    out = d / "binaries" / ("linux64" if md.fmiVersion == "2.0" else "x86_64-linux")
    out.mkdir(parents=True)
    sources = sorted(str(p) for p in (d / "sources").glob("*.c"))
    subprocess.run([CC, *CFLAGS, f"-I{fmi_headers()}", f"-I{d / 'sources'}", *sources, "-o",
                    str(out / f"{ident}.so"), "-lm"], check=True, capture_output=True)
    return d


class Instance:
    """An FMI 3.0 model-exchange instance with name-based access."""

    def __init__(self, d: Path):
        from fmpy import read_model_description
        from fmpy.fmi3 import FMU3Model

        self.md = read_model_description(d)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU3Model(guid=self.md.guid, unzipDirectory=str(d),
                             modelIdentifier=self.md.modelExchange.modelIdentifier,
                             instanceName="test")
        self.fmu.instantiate()
        self.x = np.zeros(4)
        self.dx = np.zeros(4)
        self.z = np.zeros(4)
        self._px = self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pdx = self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pz = self.z.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def set(self, values: dict) -> None:
        self.fmu.setFloat64([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names) -> list[float]:
        return self.fmu.getFloat64([self.vr[n] for n in names])

    def locked(self, names) -> list[bool]:
        return list(self.fmu.getBoolean([self.vr[f"{n}.locked"] for n in names]))

    def state(self, t: float, y) -> None:
        self.fmu.setTime(t)
        self.x[:] = y[:4]
        self.fmu.setContinuousStates(self._px, 4)

    def derivatives(self) -> np.ndarray:
        self.fmu.getContinuousStateDerivatives(self._pdx, 4)
        return self.dx.copy()

    def indicators(self) -> np.ndarray:
        self.fmu.getEventIndicators(self._pz, 4)
        return self.z.copy()

    def states(self) -> np.ndarray:
        self.fmu.getContinuousStates(self._px, 4)
        return self.x.copy()

    def update(self) -> None:
        """Event iteration."""
        while self.fmu.updateDiscreteStates()[0]:
            pass

    def start(self, t0: float) -> None:
        self.fmu.enterInitializationMode(startTime=t0)
        self.fmu.exitInitializationMode()
        self.update()
        self.fmu.enterContinuousTimeMode()


def drive_me(d: Path, sh, vehicle, inputs: dict, t_span, y0, elements, names, breaks=(),
             rtol: float = 1e-9, max_step: float = 1e-3, dt: float = 1e-3,
             params: dict | None = None, shift: int = 1):
    """Integrate the FMU in ``d`` like ``simulate.simulate``; ``inputs`` maps FMU input names to
    functions of time, ``elements`` names the shift's elements (A, B) and ``names`` the outputs
    to sample on the grid of step ``dt``, ``shift`` is the FMU's shift number. Returns (rows:
    time and ``names`` per grid time, event times)."""
    inst = Instance(d)
    c = sh.consts
    inst.set(params or {})
    inst.fmu.setInt32([inst.vr["shift"]], [shift])
    inst.set(dict(zip(("input.w", "output.w", "driveline.twist", "wheel.w"), y0)))
    window = [t_span[0], t_span[0]]

    def load(tt, yy):
        tc = min(max(tt, window[0]), window[1])
        inst.set({n: f(tc) for n, f in inputs.items()})
        inst.state(tt, yy)

    quad_names = ["motor.T", "input.w", f"{elements[0]}.T", f"{elements[0]}.slip",
                  f"{elements[1]}.T", f"{elements[1]}.slip", "road.T", "wheel.w", "output.w"]

    def rhs(tt, yy):
        load(tt, yy)
        dx = inst.derivatives()
        T_m, w_in, TA, sA, TB, sB, T_v, w_v, w_out = inst.get(quad_names)
        dtw = w_out / c["F"] - w_v
        P_damp = (c["d11"] * w_in * w_in + (c["d12"] + c["d21"]) * w_in * w_out
                  + c["d22"] * w_out * w_out + vehicle.d * dtw * dtw)
        return np.concatenate([dx, [T_m * w_in, P_damp, abs(TA * sA), abs(TB * sB),
                                    T_v * w_v]])

    def event(i):
        def g(tt, yy):
            load(tt, yy)
            return inst.indicators()[i]
        g.terminal = True
        g.direction = -1
        return g

    t0, t_end = map(float, t_span)
    load(t0, np.asarray(y0, dtype=float))
    inst.start(t0)
    y = np.concatenate([inst.states(), np.zeros(5)])
    events = [event(i) for i in range(4)]
    atol = np.array([1e-9, 1e-9, 1e-12, 1e-9] + [1e-6] * 5)
    cuts = sorted({float(b) for b in breaks if t0 < b < t_end} | {t_end})
    segments, switches = [], []
    t = t0
    while t < t_end:
        t_stop = next(b for b in cuts if b > t)
        window[:] = [np.nextafter(t, t_stop), np.nextafter(t, t_stop)]
        inst.fmu.enterEventMode()
        load(t, y)
        inst.update()
        y[:4] = inst.states()
        inst.fmu.enterContinuousTimeMode()
        window[:] = [np.nextafter(t, t_stop), np.nextafter(t_stop, t)]
        sol = solve_ivp(rhs, (t, t_stop), y, method="DOP853", rtol=rtol, atol=atol,
                        max_step=max_step, events=events, dense_output=True)
        assert sol.status >= 0, sol.message
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        snapshot = inst.fmu.getFMUState()
        if not hits:
            segments.append((t, t_stop, sol.sol, tuple(window), snapshot))
            t, y = t_stop, sol.y[:, -1].copy()
            continue
        te, i = min(hits)
        segments.append((t, te, sol.sol, tuple(window), snapshot))
        y, t = sol.y_events[i][0].copy(), te
        inst.fmu.enterEventMode()
        load(t, y)
        inst.update()
        y[:4] = inst.states()
        inst.fmu.enterContinuousTimeMode()
        switches.append(te)
        assert len(switches) < 1000, "chattering"
    grid = t0 + dt * np.arange(int(math.floor((t_end - t0) / dt + 1e-9)) + 1)
    rows = []
    for ta, tb, dense, win, snapshot in segments:
        inst.fmu.setFMUState(snapshot)
        window[:] = list(win)
        for tt in grid[(grid > ta) & (grid < tb)]:
            load(tt, dense(tt))
            rows.append([tt, *inst.get(names)])
    return np.array(rows), switches


def drive_cs(d: Path, inputs: dict, t_span, y0, names, breaks=(), h: float = 1e-4,
             params: dict | None = None, shift: int = 1, tolerance: float = 1e-9):
    """Co-simulate the FMU in ``d`` (FMI 3.0) on communication points of step ``h`` plus the
    input ``breaks``, each input held over a step at its value at mid-step (and set to its
    value at the step's end before the outputs are read). Returns rows of time and ``names``
    at the communication points."""
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(d)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU3Slave(guid=md.guid, unzipDirectory=str(d),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    s.instantiate()

    def put(values):
        s.setFloat64([vr[n] for n in values], [float(v) for v in values.values()])

    put(params or {})
    s.setInt32([vr["shift"]], [shift])
    put(dict(zip(("input.w", "output.w", "driveline.twist", "wheel.w"), y0)))
    t0, t_end = map(float, t_span)
    put({n: f(t0) for n, f in inputs.items()})
    s.enterInitializationMode(tolerance=tolerance, startTime=t0)
    s.exitInitializationMode()
    points = np.unique(np.concatenate([np.arange(t0, t_end, h), [t_end],
                                       [b for b in breaks if t0 < b < t_end]]))
    rows = [[t0, *s.getFloat64([vr[n] for n in names])]]
    for ta, tb in zip(points[:-1], points[1:]):
        put({n: f(0.5 * (ta + tb)) for n, f in inputs.items()})
        s.doStep(currentCommunicationPoint=ta, communicationStepSize=tb - ta)
        put({n: f(tb) for n, f in inputs.items()})  # the outputs at tb see the inputs at tb
        rows.append([tb, *s.getFloat64([vr[n] for n in names])])
    s.terminate()
    s.freeInstance()
    return np.array(rows)
