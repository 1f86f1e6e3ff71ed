"""The OpenSim side of :mod:`manipulability.osim`: a script run in a child interpreter (numpy and opensim only).

OpenSim's Python package ships its own CasADi library under the same soname as the ``casadi`` package the optimiser
imports, and whichever of the two loads second in a process fails on a missing symbol. So OpenSim never loads in
the caller's process: :class:`manipulability.osim.OsimModel` starts this script and sends it requests.

Protocol: frames of an 8-byte little-endian length and a pickle, requests on stdin, answers on the file descriptor
that was stdout (fd 1 itself is pointed at stderr, so nothing OpenSim prints can corrupt a frame). A request is
``(op, *args)``; an answer is ``("ok", value)`` or ``("error", message)`` with a one-line message.
"""

from __future__ import annotations

import os
import pickle
import struct
from typing import Any

import numpy as np


def _items(object_set) -> list:
    return [object_set.get(i) for i in range(object_set.getSize())]


def _first_line(e: BaseException) -> str:
    """An exception's text on one line, at most 300 characters: OpenSim's messages span lines, and the first
    ("SimTK Exception thrown at Xml.cpp:817:") says only where it was thrown, the next ones why."""
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= 300 else text[:297] + "..."


class _Refused(Exception):
    """A request refused with a one-line message for the caller."""


class _Model:
    """The loaded model: coordinates, muscles, their moment arms and lengths, and arms of its rigid bodies."""

    def __init__(self, osim, path: str):
        self.osim = osim
        try:
            model = osim.Model(path)
            for c in _items(model.getCoordinateSet()):
                c.setDefaultClamped(False)
            state = model.initSystem()
        except Exception as e:  # OpenSim raises RuntimeError with long texts
            raise _Refused(f"OpenSim model file {path} does not load: {_first_line(e)}") from None
        self.path = path
        self.model, self.state = model, state
        self.coords = _items(model.getCoordinateSet())
        self.muscles = _items(model.getMuscles())
        n = len(self.coords)
        if n == 0:
            raise _Refused(f"OpenSim model {path} has no coordinates (joints)")
        if state.getNU() != n:
            raise _Refused(f"OpenSim model {path} has {n} coordinates but {state.getNU()} mobilities: only models "
                           "with one independent coordinate per mobility are supported")
        self.u_index = self._speed_index()
        self.arms: list[_Arm] = []

    def describe(self) -> dict:
        return {
            "coordinates": tuple(c.getName() for c in self.coords),
            "muscles": tuple(mu.getName() for mu in self.muscles),
            "max_isometric_forces": np.array([mu.getMaxIsometricForce() for mu in self.muscles], dtype=float),
            "ranges": np.array([[c.getRangeMin(), c.getRangeMax()] for c in self.coords], dtype=float),
        }

    def _speed_index(self) -> np.ndarray:
        """Each coordinate's index in the generalized speeds ``u`` (the order of Simbody's matrices)."""
        s, nu = self.state, self.state.getNU()
        out = np.empty(len(self.coords), dtype=int)
        for j, c in enumerate(self.coords):
            s.setU(self.osim.Vector(nu, 0.0))
            c.setSpeedValue(s, 1.0)
            out[j] = int(np.argmax(np.abs([s.getU().get(k) for k in range(nu)])))
        s.setU(self.osim.Vector(nu, 0.0))
        if len(set(out.tolist())) != len(out):
            raise _Refused(f"OpenSim model {self.path}: coordinates do not map one to one onto mobilities")
        return out

    def _at(self, q: np.ndarray) -> None:
        for c, v in zip(self.coords, q):
            c.setValue(self.state, float(v), False)
        self.model.realizePosition(self.state)

    def moment_arms(self, Q: np.ndarray) -> np.ndarray:
        A = np.empty((Q.shape[0], len(self.coords), len(self.muscles)))
        for k, q in enumerate(Q):
            self._at(q)
            for i, mu in enumerate(self.muscles):
                for j, c in enumerate(self.coords):
                    A[k, j, i] = mu.computeMomentArm(self.state, c)
        return A

    def lengths(self, Q: np.ndarray) -> np.ndarray:
        out = np.empty((Q.shape[0], len(self.muscles)))
        for k, q in enumerate(Q):
            self._at(q)
            out[k] = [mu.getLength(self.state) for mu in self.muscles]
        return out

    def arm(self, frame: str, point, gravity) -> tuple[int, np.ndarray]:
        self.arms.append(_Arm(self, frame, np.asarray(point, dtype=float), gravity))
        return len(self.arms) - 1, self.arms[-1].gravity


class _Arm:
    """A force-free copy of the model and a station: J, M, bias torques and the station's position."""

    def __init__(self, owner: _Model, frame: str, point: np.ndarray, gravity):
        osim = owner.osim
        self.osim, self.u_index = osim, owner.u_index
        body_name, self.station = _station(owner, frame, point)
        dyn = osim.Model(owner.model)  # without forces: inverse dynamics = M qdd + C + G only
        dyn.updForceSet().clearAndDestroy()
        if gravity is not None:
            dyn.setGravity(osim.Vec3(*[float(v) for v in gravity]))
        self.dyn, self.state = dyn, dyn.initSystem()
        self.coords = _items(dyn.getCoordinateSet())
        self.body = dyn.getBodySet().get(body_name)
        self.solver = osim.InverseDynamicsSolver(dyn)
        g = dyn.getGravity()
        self.gravity = np.array([g.get(0), g.get(1), g.get(2)])

    def _at(self, q: np.ndarray, qdot: np.ndarray) -> None:
        for c, v, w in zip(self.coords, q, qdot):
            c.setValue(self.state, float(v), False)
            c.setSpeedValue(self.state, float(w))
        self.dyn.realizeVelocity(self.state)

    def posture_data(self, Q: np.ndarray, Qd: np.ndarray) -> tuple[np.ndarray, ...]:
        """(J (N, 3, n), M (N, n, n), G (N, n), C (N, n), Jdot qdot (N, 3)) in coordinate order, ground frame."""
        osim, s, ui = self.osim, self.state, self.u_index
        matter = self.dyn.getMatterSubsystem()
        mobod = self.body.getMobilizedBodyIndex()
        N, n = Q.shape
        J, M = np.empty((N, 3, n)), np.empty((N, n, n))
        G, C, a = np.empty((N, n)), np.zeros((N, n)), np.zeros((N, 3))
        zero_u = osim.Vector(n, 0.0)
        Js, Ms = osim.Matrix(), osim.Matrix()
        for k in range(N):
            self._at(Q[k], np.zeros(n))
            matter.calcStationJacobian(s, mobod, self.station, Js)
            J[k] = Js.to_numpy()[:, ui]
            matter.calcM(s, Ms)
            M[k] = Ms.to_numpy()[np.ix_(ui, ui)]
            G[k] = _vector(self.solver.solve(s, zero_u))[ui]
            if np.any(Qd[k]):
                self._at(Q[k], Qd[k])
                C[k] = _vector(self.solver.solve(s, zero_u))[ui] - G[k]
                bias = matter.calcBiasForStationJacobian(s, mobod, self.station)
                a[k] = [bias.get(0), bias.get(1), bias.get(2)]
        return J, M, G, C, a

    def positions(self, Q: np.ndarray) -> np.ndarray:
        out = np.empty((Q.shape[0], 3))
        for k, q in enumerate(Q):
            self._at(q, np.zeros(Q.shape[1]))
            x = self.body.findStationLocationInGround(self.state, self.station)
            out[k] = [x.get(0), x.get(1), x.get(2)]
        return out


def _vector(v) -> np.ndarray:
    return np.array([v.get(i) for i in range(v.size())])


def _station(owner: _Model, frame: str, point: np.ndarray):
    """The name of the body carrying ``frame`` (a body or a physical offset frame) and the station of ``point``."""
    osim, m = owner.osim, owner.model
    names = [b.getName() for b in _items(m.getBodySet())]
    offsets = {c.getName(): c.getAbsolutePathString() for c in m.getComponentsList()
               if c.getConcreteClassName() == "PhysicalOffsetFrame"}  # the whole list: a break upsets SWIG
    model_name = os.path.basename(owner.path)
    if frame in names:
        found = m.getBodySet().get(frame)
    elif frame in offsets:
        found = osim.PhysicalFrame.safeDownCast(m.getComponent(offsets[frame]))
    else:
        raise _Refused(f"frame {frame!r} is not a body or offset frame of {model_name}; bodies are {names}, offset "
                       f"frames {sorted(offsets)}")
    base = found.findBaseFrame()
    station = found.findTransformInBaseFrame().shiftFrameStationToBase(osim.Vec3(*point.tolist()))
    if base.getName() not in names:
        raise _Refused(f"frame {frame!r} of {model_name} is fixed to ground: it has no motion to be a task")
    return base.getName(), station


def _serve(osim, rfile, wfile) -> None:
    model: _Model | None = None
    reply: tuple[str, Any]
    answer: Any
    while True:
        head = rfile.read(8)
        if len(head) < 8:
            return
        request = pickle.loads(rfile.read(struct.unpack("<Q", head)[0]))
        op, args = request[0], request[1:]
        try:
            if op == "exit":
                return
            if op == "load":
                model = _Model(osim, *args)
                answer = model.describe()
            else:
                assert model is not None, "no model loaded"
                if op in ("moment_arms", "lengths", "arm"):
                    answer = getattr(model, op)(*args)
                elif op == "posture_data":
                    answer = model.arms[args[0]].posture_data(*args[1:])
                elif op == "positions":
                    answer = model.arms[args[0]].positions(*args[1:])
                else:
                    raise _Refused(f"unknown request {op!r}")
            reply = ("ok", answer)
        except _Refused as e:
            reply = ("error", str(e))
        except Exception as e:  # an OpenSim failure on a request: one line for the caller
            reply = ("error", f"OpenSim failed on {op}: {type(e).__name__}: {_first_line(e)}")
        data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
        wfile.write(struct.pack("<Q", len(data)) + data)
        wfile.flush()


def main() -> None:
    out_fd = os.dup(1)
    os.dup2(2, 1)  # whatever OpenSim or a library prints goes to stderr, never into the answers
    rfile, wfile = os.fdopen(0, "rb", buffering=0), os.fdopen(out_fd, "wb")
    try:
        import opensim as osim
    except ImportError as e:
        data = pickle.dumps(("error", f"the opensim package does not import: {_first_line(e)}"))
        wfile.write(struct.pack("<Q", len(data)) + data)
        wfile.flush()
        return
    osim.Logger.removeFileSink()  # else its first message creates opensim.log in the working directory
    osim.Logger.setLevelString("Warn")  # not "[info] Loaded model ..." for every load
    data = pickle.dumps(("ok", "ready"))
    wfile.write(struct.pack("<Q", len(data)) + data)
    wfile.flush()
    _serve(osim, rfile, wfile)


if __name__ == "__main__":
    main()
