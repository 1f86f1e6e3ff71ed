"""Benchmark: actuator sizing (issue 13) by ``size_actuators`` against the same model handed to cvxpy naively.

The problem: a 7-joint spatial arm under gravity with 9 actuators (7 mono-articular, 2 bi-articular tendons spanning
joints 2-4 and 4-6), sized at minimum total output [N m] for

* a trajectory of ``T`` samples (minimum-jerk through four waypoints, ``optimize.sizing.trajectory.minimum_jerk``,
  with a 2 kg payload): peak ``|u_i(t)| <= L_i`` and RMS ``RMS_t u_i <= 0.5 L_i``;
* ``T / 10`` postures x 8 required vertices: the tip must be able to exert every corner of the force box
  ``|Fx|, |Fy|, |Fz| <= 20 N`` while holding the arm's weight (MFE task set).

The full size is ``T = 10,000`` and 1,000 postures (18,000 samples in all).

* ours: ``size_actuators(arm, start, [trajectory, task set])``, end to end (its inverse dynamics and posture data
  included), median of repeats.
* baseline: what a user would write in cvxpy: one ``cp.Variable(9)`` per sample, a Python loop adding
  ``A @ u == tau`` and the box ``-L <= u <= L`` per sample, one norm per actuator over the stacked trajectory forces,
  Clarabel. It is handed the joint torques precomputed (its time excludes the dynamics) and is timed from building
  the model to the solution. Beyond ``NAIVE_SUBSET`` trajectory samples it is timed on a subset (the same
  waypoints sampled ``NAIVE_SUBSET`` times and the first tenth as many postures) and scaled linearly in the number of
  samples (its cost grows faster than linearly, so this favours the baseline); the row says so.
* agreement: the optimal costs of both on the problem the baseline solved (the subset where scaled).
* peak memory: the peak resident memory each solve adds (``VmHWM`` after resetting it, in a forked child, untimed;
  native memory of the solvers included), at full size where the naive model ran in full, else on the subset too;
  the process's maximum resident set (``resource.getrusage``) is printed at the end.
* scaling: our time for T = 100, 1k, 10k, 100k (postures T / 10), each against the naive model (full or subset and
  scaled), and the exponent of a least-squares fit of log time against log samples.

The arm is the Panda of example-robot-data where that package is installed (offline), else a Panda-like 7-DoF
pinocchio model built here from Franka's published kinematic parameters with approximate link inertias.
"""

from __future__ import annotations

import multiprocessing
import resource
import statistics
import sys
import time
import warnings
from pathlib import Path

import cvxpy as cp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import record  # noqa: E402

from manipulability import Actuation, PinocchioArm  # noqa: E402
from optimize.sizing import TaskSetRequirement, TrajectoryRequirement, box_vertices, size_actuators  # noqa: E402
from optimize.sizing.trajectory import minimum_jerk  # noqa: E402

FULL_SAMPLES = 10_000
POSTURES_PER_SAMPLE = 0.1  # task-set postures per trajectory sample (1,000 at full size)
SCALING = (100, 1_000, 10_000, 100_000)
RMS_RATIO = 0.5
PAYLOAD = 2.0  # kg
FORCE = 20.0  # N, half-width of the required force box
#: Trajectory samples (and postures / 10) up to which the naive model is timed in full; beyond, on this subset and
#: scaled linearly. Its time grows faster than linearly (its RMS norm over 10,000 stacked Variables alone is "too many
#: subexpressions" for cvxpy): in a trial run the full 10,000-sample model had not finished after 12 minutes, where
#: linear scaling of the subset predicts about 2.
NAIVE_SUBSET = 1_000
REPEATS = 3
GRAVITY = np.array([0.0, 0.0, -9.81])

# Franka Emika Panda, modified DH (Craig): a_{i-1}, d_i, alpha_{i-1}; flange 0.107 m, hand TCP 0.1034 m beyond
PANDA_DH = [(0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2), (0.0825, 0.0, np.pi / 2),
            (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2), (0.088, 0.0, np.pi / 2)]
PANDA_MASSES = [4.97, 0.646, 3.23, 3.59, 1.23, 1.67, 0.735 + 0.73]  # kg (the last with the hand)
PANDA_LIMITS = np.array([[-2.8973, 2.8973], [-1.7628, 1.7628], [-2.8973, 2.8973], [-3.0718, -0.0698],
                         [-2.8973, 2.8973], [-0.0175, 3.7525], [-2.8973, 2.8973]])


def panda_like_model():
    """A 7-DoF pinocchio model with the Panda's kinematics (revolute z joints placed by modified DH) and rod-like
    link inertias of the Panda's link masses; tip frame ``tcp``."""
    import pinocchio as pin

    model = pin.Model()
    model.name = "panda_like"
    parent = 0
    for i, ((a, d, alpha), mass) in enumerate(zip(PANDA_DH, PANDA_MASSES)):
        R = pin.utils.rotate("x", alpha)
        placement = pin.SE3(R, np.array([a, 0.0, 0.0]) + R @ np.array([0.0, 0.0, d]))  # Rx(alpha) Tx(a) Tz(d)
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}",
                             np.full(1, 87.0), np.full(1, 2.6), PANDA_LIMITS[i, :1], PANDA_LIMITS[i, 1:])
        com = np.array([0.0, 0.0, 0.05 if i < 6 else 0.1])
        model.appendBodyToJoint(jid, pin.Inertia(mass, com, np.diag([0.01, 0.01, 0.005]) * mass), pin.SE3.Identity())
        parent = jid
    model.addFrame(pin.Frame("tcp", parent, 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.107 + 0.1034])),
                             pin.FrameType.OP_FRAME))
    return model


def seven_joint_arm() -> tuple[PinocchioArm, str]:
    try:
        import example_robot_data as erd
        import pinocchio as pin

        robot = erd.load("panda")
        model = pin.buildReducedModel(robot.model, [robot.model.getJointId(n) for n in
                                                     ("panda_finger_joint1", "panda_finger_joint2")],
                                      np.concatenate([robot.q0[:7], [0.02, 0.02]]))
        return PinocchioArm(model, "panda_hand_tcp", task="position", gravity=GRAVITY), "Panda (example-robot-data)"
    except Exception:  # not installed, or the data cannot be loaded offline
        return (PinocchioArm(panda_like_model(), "tcp", task="position", gravity=GRAVITY),
                "Panda-like 7-DoF pinocchio model (Franka DH, approximate inertias)")


def nine_actuators() -> Actuation:
    A = np.zeros((7, 9))
    A[:, :7] = np.eye(7)
    A[[1, 3], 7] = 0.7  # tendon over the shoulder (joint 2) and elbow (joint 4)
    A[[3, 5], 8] = (0.5, -0.5)  # tendon over the elbow and wrist pitch (joint 6)
    return Actuation(A, np.ones(9), names=tuple(f"m{j + 1}" for j in range(7)) + ("tendon24", "tendon46"))


def requirements(arm, T: int, seed: int = 0):
    """The trajectory of T samples and the task set at T / 10 postures (our API) and their joint torques."""
    rng = np.random.default_rng(seed)
    lo, hi = PANDA_LIMITS[:, 0], PANDA_LIMITS[:, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    waypoints = mid + 0.6 * half * rng.uniform(-1.0, 1.0, (4, 7))
    traj = minimum_jerk(waypoints, [1.5, 1.0, 1.5], samples=(T - 1) // 3)
    q, qd, qdd = traj.q[:T], traj.qdot[:T], traj.qddot[:T]
    postures = mid + 0.8 * half * rng.uniform(-1.0, 1.0, (max(1, round(POSTURES_PER_SAMPLE * T)), 7))
    vertices = box_vertices([FORCE, FORCE, FORCE])
    reqs = [TrajectoryRequirement(q, qd, qdd, payload_mass=PAYLOAD, rms_ratio=RMS_RATIO, name="trajectory"),
            TaskSetRequirement("MFE", postures, vertices, name="force box")]
    return reqs, (q, qd, qdd, postures, vertices)


def naive_torques(arm, samples):
    """Joint torques of every sample: the trajectory's inverse dynamics and J^T f + G(q) at every posture/vertex."""
    q, qd, qdd, postures, vertices = samples
    tau_traj = arm.inverse_dynamics(q, qd, qdd, payload_mass=PAYLOAD)
    data = arm.posture_data(postures)
    tau_task = (np.einsum("pkn,vk->pvn", data.J, vertices) + data.gravity[:, None, :]).reshape(-1, arm.n_joints)
    return tau_traj, tau_task


NAIVE_STATUS: set[str] = set()  # the statuses the naive model's solves ended with


def naive_cvxpy(A: np.ndarray, tau_traj: np.ndarray, tau_task: np.ndarray) -> float:
    """One Variable per sample, one constraint group per sample added in a loop, Clarabel: the optimal cost."""
    m = A.shape[1]
    L = cp.Variable(m, nonneg=True)
    cons, traj_u = [], []
    for tau in tau_traj:
        u = cp.Variable(m)
        cons += [A @ u == tau, u <= L, u >= -L]
        traj_u.append(u)
    U = cp.vstack(traj_u)
    cons += [cp.norm(U[:, i], 2) <= RMS_RATIO * np.sqrt(len(traj_u)) * L[i] for i in range(m)]
    for tau in tau_task:
        u = cp.Variable(m)
        cons += [A @ u == tau, u <= L, u >= -L]
    prob = cp.Problem(cp.Minimize(cp.sum(L)), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Solution may be inaccurate": reported in the row instead
        prob.solve(solver="CLARABEL")
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SystemExit(f"the naive cvxpy model ended {prob.status}")
    NAIVE_STATUS.add(prob.status)
    return float(prob.value)


def timed(fn, repeats: int):
    """(median wall time [s], last result)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _status_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"no {field} in /proc/self/status")


def peak_memory(fn) -> float:
    """Peak resident memory [MB] that ``fn`` adds, run in a forked child: the child resets its high-water mark to
    its resident set (``/proc/self/clear_refs``), runs ``fn`` and reports ``VmHWM`` minus the resident set before
    (native allocations, Clarabel's included; a forked child otherwise inherits the parent's peak)."""
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe()

    def run():
        Path("/proc/self/clear_refs").write_text("5")
        before = _status_kb("VmRSS")
        fn()
        child.send((_status_kb("VmHWM") - before) / 1024)

    proc = ctx.Process(target=run)
    proc.start()
    grown = parent.recv()
    proc.join()
    return grown


class Naive:
    """The naive model's time at each size: in full where the estimate from the subset fits the budget, otherwise on
    the subset and scaled linearly in the number of samples; with both optimal costs of the problem it solved."""

    def __init__(self, arm, start):
        self.arm, self.start, self.runs = arm, start, {}
        self.per_sample = None
        self.per_sample = self.at(NAIVE_SUBSET)[0] / n_samples(NAIVE_SUBSET)

    def at(self, T: int):
        """(seconds at T, subset T or None, naive cost, our cost on the same problem, naive inputs)."""
        full = T <= NAIVE_SUBSET  # larger models grow faster than linearly (see NAIVE_SUBSET)
        Tn = T if full else NAIVE_SUBSET
        if Tn not in self.runs:
            reqs, samples = requirements(self.arm, Tn)
            inputs = naive_torques(self.arm, samples)
            t, cost = timed(lambda: naive_cvxpy(self.start.alignment, *inputs), 1)
            self.runs[Tn] = (t, cost, size_actuators(self.arm, self.start, reqs).cost, inputs)
        t, cost, ours, inputs = self.runs[Tn]
        return t * n_samples(T) / n_samples(Tn), (None if full else Tn), cost, ours, inputs


def n_samples(T: int) -> int:
    """Samples in all: T trajectory samples and 8 vertices at each of T / 10 postures."""
    return T + 8 * max(1, round(POSTURES_PER_SAMPLE * T))


def main() -> int:
    arm, arm_label = seven_joint_arm()
    start = nine_actuators()
    print(f"arm: {arm_label}; 9 actuators (7 mono-articular, 2 bi-articular); trajectory peak + RMS (ratio "
          f"{RMS_RATIO}) with a {PAYLOAD} kg payload, MFE force box |F| <= {FORCE} N per axis (8 vertices) under "
          "gravity", flush=True)
    naive = Naive(arm, start)
    print(f"naive model on T={NAIVE_SUBSET}: {naive.per_sample * n_samples(NAIVE_SUBSET):.3g} s", flush=True)

    # -- full size: 10,000 samples and 1,000 postures x 8 vertices -----------------------------------------------
    T = FULL_SAMPLES
    reqs, _ = requirements(arm, T)
    t_full, result = timed(lambda: size_actuators(arm, start, reqs), REPEATS)
    t_ours = t_full
    t_naive, subset, naive_cost, ours_cost, inputs = naive.at(T)
    mem_ours = peak_memory(lambda: size_actuators(arm, start, reqs))
    mem_naive = peak_memory(lambda: naive_cvxpy(start.alignment, *inputs))
    if subset is None:
        mem_note = f"peak memory (VmHWM growth) ours {mem_ours:.0f} MB vs naive {mem_naive:.0f} MB"
    else:
        reqs_sub, _ = requirements(arm, subset)
        mem_sub = peak_memory(lambda: size_actuators(arm, start, reqs_sub))
        mem_note = (f"peak memory (VmHWM growth) ours {mem_ours:.0f} MB at full size; on the subset ours "
                    f"{mem_sub:.0f} MB vs naive {mem_naive:.0f} MB")
    rel = abs(ours_cost - naive_cost) / abs(naive_cost)
    where = "" if subset is None else f" (on the subset T={subset})"
    baseline = ("cvxpy naive (one Variable and constraint group per sample in a Python loop, Clarabel), torques "
                "precomputed" + ("" if subset is None else ", timed on a subset and scaled"))
    sizes = (f"T={T} samples + {round(POSTURES_PER_SAMPLE * T)} postures x 8 vertices, n=7, m=9"
             + ("" if subset is None else f", naive subset T={subset} + {round(POSTURES_PER_SAMPLE * subset)} "
                                          "postures"))
    record(comparison="sizing, 7-joint arm: trajectory peak + RMS and a force box",
           ours=f"size_actuators ({result.solver}, certificate {result.certificate.kind})", baseline=baseline,
           sizes=sizes, ratio=t_naive / t_ours, repeats=REPEATS, ours_s=t_ours, baseline_s=t_naive,
           agreement=(f"times {t_ours:.3g} s vs {t_naive:.3g} s; cost ours {ours_cost:.10g} vs naive "
                      f"{naive_cost:.10g} N m{where} (rel. diff {rel:.1e}); {mem_note}; naive Clarabel status "
                      f"{'/'.join(sorted(NAIVE_STATUS))}; arm: {arm_label}"))

    # -- scaling of our time, 100 .. 100,000 samples ---------------------------------------------------------------
    rows = []
    for T in SCALING:
        reqs, _ = requirements(arm, T)
        reps = 1 if T >= 100_000 else REPEATS
        if T == FULL_SAMPLES:  # measured above
            t_ours, reps = t_full, REPEATS
        else:
            t_ours, _ = timed(lambda: size_actuators(arm, start, reqs), reps)  # noqa: B023 (called at once)
        t_base, sub, n_cost, o_cost, _ = naive.at(T)
        rows.append((T, reps, t_ours, t_base, sub, n_cost, o_cost))
        print(f"T={T}: ours {t_ours:.3g} s", flush=True)
    counts = np.array([n_samples(T) for T, *_ in rows], float)
    exponent = float(np.polyfit(np.log(counts), np.log([r[2] for r in rows]), 1)[0])
    last = float(np.log(rows[-1][2] / rows[-2][2]) / np.log(counts[-1] / counts[-2]))  # the largest decade alone
    for T, reps, t_ours, t_base, sub, n_cost, o_cost in rows:
        rel = abs(o_cost - n_cost) / abs(n_cost)
        record(comparison="sizing scaling, 7-joint arm, 9 actuators", ours="size_actuators",
               baseline="cvxpy naive" + ("" if sub is None else ", timed on a subset and scaled"),
               sizes=f"T={T} + {round(POSTURES_PER_SAMPLE * T)} postures x 8" + ("" if sub is None else
                                                                                   f" (naive subset T={sub})"),
               ratio=t_base / t_ours, repeats=reps, ours_s=t_ours, baseline_s=t_base,
               agreement=(f"ours {t_ours:.3g} s vs naive {t_base:.3g} s; cost rel. diff {rel:.1e}"
                          f"{'' if sub is None else ' on the subset'}; fitted exponent of our time over "
                          f"{int(counts[0])}..{int(counts[-1])} samples: {exponent:.2f} ({last:.2f} over the last "
                          "decade alone)"))
    print(f"fitted exponent of our time against samples: {exponent:.2f}; over the last decade alone {last:.2f}")
    print(f"process maximum resident set (getrusage): {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"
          " MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
