"""OpenSim models through the osim extra: moment arms against finite differences of OpenSim's own lengths and
against our via-point actuators on the equivalent arms, J / M / bias torques against pinocchio on the equivalent
URDFs, forces and names against the .osim XML read independently, refusals of bad files."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from manipulability.arms.pinocchio_arm import PinocchioArm
from manipulability.arms.planar import PlanarArm
from manipulability.errors import ModelError, ShapeError, ValueDomainError
from manipulability.moment_arms import MomentArmTable, ViaPointActuators
from manipulability.osim import OsimArm, OsimModel, opensim_installed

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "configs" / "models"
PLANAR_OSIM = MODELS / "planar_arm_6_muscles.osim"
PLANAR_URDF = MODELS / "planar_arm.urdf"
ARM7_OSIM = MODELS / "arm7_muscles.osim"
ARM7_URDF = MODELS / "arm7.urdf"
GRAVITY = (0.0, -9.81, 0.0)  # OpenSim's default, written into both models



HAVE_OPENSIM = opensim_installed()  # found, not imported: this process may import casadi (module docstring)
#: The tests that load a model; the refusals before OpenSim is needed and the missing-extra tests run without it.
needs_opensim = pytest.mark.skipif(not HAVE_OPENSIM, reason="the osim extra is not installed (pip install "
                                   "actdesign[osim]); the Makefile's set-up installs it: these run in make test and CI")


def _loaded(path):
    """An OsimModel of ``path`` for a module's tests (skipped, with the reason, without the osim extra)."""
    if not HAVE_OPENSIM:
        pytest.skip("the osim extra is not installed (pip install actdesign[osim])")
    with OsimModel(path) as model:
        yield model


@pytest.fixture(scope="module")
def planar():
    yield from _loaded(PLANAR_OSIM)


@pytest.fixture(scope="module")
def arm7():
    yield from _loaded(ARM7_OSIM)


def _postures(model: OsimModel, N: int, seed: int) -> np.ndarray:
    lo, hi = model.joint_limits
    return lo + (hi - lo) * np.random.default_rng(seed).random((N, model.n_joints))


# -- the .osim file read without OpenSim ------------------------------------------------------------------------------

def _xml_muscles(path: Path):
    """(name, F_max, [(body, (x, y, z))]) of every muscle, read from the XML with ElementTree."""
    out = []
    for el in ET.parse(path).getroot().iter():
        path_points = el.find("GeometryPath/PathPointSet/objects")
        force = el.find("max_isometric_force")
        if path_points is None or force is None:
            continue
        points = []
        for pp in path_points.findall("PathPoint"):
            body = pp.findtext("socket_parent_frame").rsplit("/", 1)[-1]
            points.append((body, tuple(float(v) for v in pp.findtext("location").split())))
        out.append((el.get("name"), float(force.text), points))
    return out


def _xml_coordinates(path: Path) -> list[str]:
    return [c.get("name") for c in ET.parse(path).getroot().iter("Coordinate")]


def _xml_ranges(path: Path) -> np.ndarray:
    return np.array([[float(v) for v in c.findtext("range").split()]
                     for c in ET.parse(path).getroot().iter("Coordinate")])


@needs_opensim
@pytest.mark.parametrize("path", [PLANAR_OSIM, ARM7_OSIM], ids=["planar", "arm7"])
def test_names_and_max_isometric_forces_read_back(path, request):
    model = request.getfixturevalue("arm7" if path == ARM7_OSIM else "planar")
    muscles = _xml_muscles(path)
    assert model.coordinates == tuple(_xml_coordinates(path))
    np.testing.assert_array_equal(np.stack(model.joint_limits, axis=1), _xml_ranges(path))
    assert model.muscles == tuple(name for name, _, _ in muscles)
    np.testing.assert_array_equal(model.max_isometric_forces, [f for _, f, _ in muscles])
    lo, hi = model.limits
    np.testing.assert_array_equal(lo, np.zeros(len(muscles)))
    np.testing.assert_array_equal(hi, [f for _, f, _ in muscles])
    assert len(model.muscles) >= (20 if path == ARM7_OSIM else 6)


# -- moment arms ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["planar", "arm7"])
def test_moment_arms_are_minus_dl_dq_by_finite_differences(name, request):
    """OpenSim's sign: computeMomentArm = -d getLength / dq (central differences, h = 1e-6)."""
    model = request.getfixturevalue(name)
    q = _postures(model, 6, seed=1)
    A = model.muscle_moment_arms(q)
    h = 1e-6
    n = model.n_joints
    fd = np.stack([-(model.muscle_lengths(q + h * np.eye(n)[j]) - model.muscle_lengths(q - h * np.eye(n)[j]))
                   / (2 * h) for j in range(n)], axis=1)
    assert A.shape == (6, n, len(model.muscles))
    np.testing.assert_allclose(A, fd, rtol=0, atol=1e-6)
    assert np.max(np.abs(A)) > 0.01  # moment arms of centimetres, not a vacuous zero


def test_moment_arm_signs_are_those_of_the_planar_muscles(planar):
    """Flexors (shortening as the joint angle grows) have positive moment arms over the whole range."""
    q = np.stack(np.meshgrid(np.linspace(-0.5, 2.0, 11), np.linspace(0.0, 2.4, 11)), -1).reshape(-1, 2)
    A = planar.muscle_moment_arms(q)
    col = {name: i for i, name in enumerate(planar.muscles)}
    assert np.all(A[:, 0, col["shoulder_flexor"]] > 0) and np.all(A[:, 0, col["shoulder_extensor"]] < 0)
    assert np.all(A[:, 1, col["brachialis"]] > 0) and np.all(A[:, 1, col["triceps_lateral"]] < 0)
    assert np.all(A[:, :, col["biceps"]] > 0) and np.all(A[:, :, col["triceps_long"]] < 0)
    np.testing.assert_array_equal(A[:, 1, :2], 0.0)  # mono-articular shoulder muscles do not cross the elbow


def _via_points(path: Path, body_of) -> ViaPointActuators:
    muscles = _xml_muscles(path)
    return ViaPointActuators([[body_of(b, p) for b, p in points] for _, _, points in muscles],
                             [name for name, _, _ in muscles])


def test_moment_arms_equal_via_point_actuators_on_the_planar_arm(planar):
    """Our ViaPointActuators on the PlanarArm and on the URDF with the path points of the .osim XML."""
    links = {"ground": 0, "humerus": 1, "forearm": 2}
    on_planar = _via_points(PLANAR_OSIM, lambda b, p: (links[b], p[:2]))
    on_urdf = _via_points(PLANAR_OSIM, lambda b, p: (b, p))
    arm = PlanarArm([0.30, 0.25], [2.0, 1.5])
    urdf = PinocchioArm.from_urdf(PLANAR_URDF, "hand", task="planar")
    q = _postures(planar, 25, seed=2)
    A = planar.muscle_moment_arms(q)
    np.testing.assert_allclose(A, on_planar.moment_arms(arm, q), rtol=0, atol=1e-8)
    np.testing.assert_allclose(A, on_urdf.moment_arms(urdf, q), rtol=0, atol=1e-8)
    np.testing.assert_allclose(planar.muscle_lengths(q), on_planar.length(arm, q), rtol=0, atol=1e-8)


def test_moment_arms_equal_via_point_actuators_on_the_7_joint_urdf(arm7):
    on_urdf = _via_points(ARM7_OSIM, lambda b, p: (b, p))
    urdf = PinocchioArm.from_urdf(ARM7_URDF, "hand_point")
    q = _postures(arm7, 8, seed=3)
    np.testing.assert_allclose(arm7.muscle_moment_arms(q), on_urdf.moment_arms(urdf, q), rtol=0, atol=1e-8)
    np.testing.assert_allclose(arm7.muscle_lengths(q), on_urdf.length(urdf, q), rtol=0, atol=1e-8)


def test_moment_arm_model_and_actuation(planar):
    arm = planar.arm("hand", task="planar")
    model = planar.moment_arm_model()
    q = _postures(planar, 4, seed=4)
    assert model.names == planar.muscles
    np.testing.assert_array_equal(model.moment_arms(arm, q), planar.muscle_moment_arms(q))
    np.testing.assert_array_equal(model.moment_arms(arm, q[0]), planar.muscle_moment_arms(q[0]))
    np.testing.assert_array_equal(model.length(arm, q), planar.muscle_lengths(q))
    qdot = np.array([0.3, -0.7])
    np.testing.assert_allclose(model.speed(arm, q, qdot), np.einsum("kjm,j->km", planar.muscle_moment_arms(q), qdot))
    with pytest.raises(ShapeError, match="the arm has 7 joints but planar_arm_6_muscles.osim has 2"):
        model.moment_arms(PinocchioArm.from_urdf(ARM7_URDF, "hand_point"), np.zeros(7))
    act = planar.actuation(arm)
    np.testing.assert_array_equal(act.lower, 0.0)
    np.testing.assert_array_equal(act.upper, planar.max_isometric_forces)
    np.testing.assert_allclose(act.alignments(q), planar.muscle_moment_arms(q), rtol=0, atol=0)


def test_table_export_reads_back_without_opensim(planar, tmp_path):
    q = _postures(planar, 5, seed=5)
    table = planar.table(q)
    table.save_npz(tmp_path / "planar.npz")
    table.save_csv(tmp_path / "planar.csv")
    arm = PlanarArm([0.30, 0.25], [2.0, 1.5])
    for f in (MomentArmTable.from_npz(tmp_path / "planar.npz"), MomentArmTable.from_csv(tmp_path / "planar.csv")):
        assert f.names == planar.muscles
        np.testing.assert_allclose(f.moment_arms(arm, q), planar.muscle_moment_arms(q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(f.length(arm, q), planar.muscle_lengths(q), rtol=0, atol=1e-15)


# -- Jacobian, mass matrix and bias torques -------------------------------------------------------------------------

@pytest.mark.parametrize("case", ["planar", "arm7"])
def test_posture_data_equals_pinocchio_on_the_equivalent_urdf(case, request):
    osim_path, urdf_path, frame, task = {
        "planar": (PLANAR_OSIM, PLANAR_URDF, "hand", "planar"),
        "arm7": (ARM7_OSIM, ARM7_URDF, "hand_point", "position"),
    }[case]
    model = request.getfixturevalue(case)
    arm = model.arm(frame, task=task)
    ref = PinocchioArm.from_urdf(urdf_path, frame, task=task, gravity=GRAVITY)
    q = _postures(model, 6, seed=6)
    qdot = np.random.default_rng(7).normal(size=q.shape)
    ours, theirs = arm.posture_data(q, qdot), ref.posture_data(q, qdot)
    for field in ("J", "M", "gravity", "coriolis", "jdot_qdot", "g_task"):
        np.testing.assert_allclose(getattr(ours, field), getattr(theirs, field), rtol=0, atol=1e-10, err_msg=field)
    np.testing.assert_allclose(arm.forward_kinematics(q), ref.forward_kinematics(q), rtol=0, atol=1e-12)
    assert arm.joint_names == model.coordinates
    assert np.max(np.abs(ours.J)) > 0.1 and np.max(np.abs(ours.M)) > 0.01


def test_planar_posture_data_equals_the_analytic_planar_arm(planar):
    q = _postures(planar, 5, seed=8)
    ours = planar.arm("hand", task="planar", gravity=(0.0, 0.0, 0.0)).posture_data(q)
    ref = PlanarArm([0.30, 0.25], [2.0, 1.5]).posture_data(q)
    np.testing.assert_allclose(ours.J, ref.J, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.M, ref.M, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ours.gravity, 0.0)


def test_a_point_on_an_offset_frame_is_the_point_on_its_body(planar):
    """``hand`` is forearm + (0.25, 0, 0): a point on it is that point moved onto the forearm."""
    on_frame = planar.arm("hand", point=(0.0, 0.05, 0.0), task="position")
    on_body = planar.arm("forearm", point=(0.25, 0.05, 0.0), task="position")
    q = _postures(planar, 3, seed=9)
    np.testing.assert_allclose(on_frame.jacobian(q), on_body.jacobian(q), rtol=0, atol=1e-14)


def test_arm_refusals(planar):
    with pytest.raises(ModelError, match="frame 'wrist' is not a body or offset frame of planar_arm_6_muscles.osim"):
        planar.arm("wrist")
    with pytest.raises(ModelError, match="frame 'ground_offset' .* is fixed to ground"):
        planar.arm("ground_offset")
    with pytest.raises(ValueDomainError, match="task must be one of"):
        planar.arm("hand", task="full")
    with pytest.raises(ShapeError, match="point must be 3 finite coordinates"):
        planar.arm("hand", point=(0.1, 0.2))
    with pytest.raises(ShapeError, match=r"q must have shape \(N, 2\)"):
        planar.muscle_moment_arms(np.zeros(3))
    assert isinstance(planar.arm("hand"), OsimArm)


# -- files -----------------------------------------------------------------------------------------------------------

def _bad_files(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    truncated = tmp_path / "truncated.osim"
    truncated.write_text(PLANAR_OSIM.read_text(encoding="utf-8")[:5000], encoding="utf-8")
    binary = tmp_path / "binary.osim"
    binary.write_bytes(bytes(range(256)) * 4)
    empty = tmp_path / "empty.osim"
    empty.write_text("", encoding="utf-8")
    broken = tmp_path / "broken_model.osim"  # valid XML, an OpenSim document, but a joint to a body that is not there
    broken.write_text(PLANAR_OSIM.read_text(encoding="utf-8").replace("/bodyset/humerus", "/bodyset/femur"),
                      encoding="utf-8")
    with_dtd = tmp_path / "with_dtd.osim"  # OpenSim fails on it with "The given Node was not an Element"
    text = PLANAR_OSIM.read_text(encoding="utf-8")
    head, _, rest = text.partition("?>")
    with_dtd.write_text(head + '?>\n<!DOCTYPE OpenSimDocument [<!ENTITY f "5000">]>' + rest, encoding="utf-8")
    return {
        "dtd": (with_dtd, r"declares a DTD \(<!DOCTYPE OpenSimDocument>, line 2\)"),
        "missing": (tmp_path / "nope.osim", "does not exist"),
        "folder": (tmp_path, "does not exist or is not a regular file"),
        "truncated": (truncated, "is not readable XML"),
        "binary": (binary, "is not readable XML"),
        "empty": (empty, "is not readable XML"),
        "urdf": (PLANAR_URDF, "is not an OpenSim model .*<robot>"),
        "broken": (broken, "does not load"),
    }


@pytest.mark.parametrize("case", ["dtd", "missing", "folder", "truncated", "binary", "empty", "urdf",
                                  pytest.param("broken", marks=needs_opensim)])
def test_bad_files_are_refused_in_one_line_naming_the_file(case, tmp_path):
    path, message = _bad_files(tmp_path)[case]
    with pytest.raises(ModelError, match=message) as info:
        OsimModel(path)
    text = str(info.value)
    assert str(path) in text and "\n" not in text


def test_opensim_missing_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "opensim", None)  # find_spec -> None: not installed
    with pytest.raises(ModelError, match=r"pip install actdesign\[osim\].*planar_arm_6_muscles.osim") as info:
        OsimModel(PLANAR_OSIM)
    assert "\n" not in str(info.value)


def test_manipulability_imports_without_opensim():
    code = ("import sys; sys.modules['opensim'] = None\n"
            "import manipulability, manipulability.moment_arms, manipulability.osim\n"
            "assert 'opensim' not in [m for m in sys.modules if sys.modules[m] is not None]\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=120)


@needs_opensim
def test_loading_writes_no_log_file_into_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    broken = tmp_path / "broken.osim"  # OpenSim logs its error before raising
    broken.write_text(PLANAR_OSIM.read_text(encoding="utf-8").replace("/bodyset/humerus", "/bodyset/femur"),
                      encoding="utf-8")
    with pytest.raises(ModelError):
        OsimModel(broken)
    with OsimModel(PLANAR_OSIM) as model:
        model.arm("hand").posture_data(np.zeros(2))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.osim"]


_BOTH = """
import sys
import numpy as np
from manipulability.osim import OsimModel
first = sys.argv[1]
if first == "casadi":
    import casadi
with OsimModel(sys.argv[2]) as model:
    A = model.muscle_moment_arms(np.array([0.3, 1.0]))
    J = model.arm("hand", task="planar").jacobian(np.array([0.3, 1.0]))
import casadi
x = casadi.SX.sym("x")
assert float(casadi.Function("f", [x], [x ** 2])(3.0)) == 9.0
assert "opensim" not in sys.modules
print(A.shape, J.shape)
"""


@needs_opensim
@pytest.mark.parametrize("first", ["casadi", "opensim"])
def test_opensim_models_and_casadi_work_in_one_process(first):
    """OpenSim's bundled CasADi and the casadi package cannot share a process: the model runs in a child."""
    done = subprocess.run([sys.executable, "-c", _BOTH, first, str(PLANAR_OSIM)], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["(2,", "6)", "(2,", "2)"]


@needs_opensim
def test_a_closed_model_and_a_dead_process_are_refused_in_one_line():
    model = OsimModel(PLANAR_OSIM)
    table = model.table(np.zeros((1, 2)))
    model.close()
    with pytest.raises(ModelError, match="planar_arm_6_muscles.osim is closed"):
        model.muscle_moment_arms(np.zeros(2))
    assert table.moment_arms(PlanarArm([0.30, 0.25], [2.0, 1.5]), np.zeros(2)).shape == (2, 6)
    model = OsimModel(PLANAR_OSIM)
    model._worker._proc.kill()
    with pytest.raises(ModelError, match=r"the OpenSim process for planar_arm_6_muscles.osim stopped \(exit code -9\)"):
        model.muscle_lengths(np.zeros(2))


@needs_opensim
def test_a_pickled_arm_and_model_load_again(planar):
    import pickle

    arm = planar.arm("hand", point=(0.0, 0.01, 0.0), task="planar", gravity=(0.0, -3.0, 0.0))
    q = _postures(planar, 3, seed=10)
    copy = pickle.loads(pickle.dumps(arm))
    assert copy.osim_model is not planar and copy.osim_model.muscles == planar.muscles
    for field in ("J", "M", "gravity", "g_task"):
        np.testing.assert_array_equal(getattr(copy.posture_data(q), field), getattr(arm.posture_data(q), field))
    np.testing.assert_array_equal(copy.osim_model.muscle_moment_arms(q), planar.muscle_moment_arms(q))
    copy.osim_model.close()


@needs_opensim
def test_capability_polytopes_of_the_osim_actuation_are_those_of_its_moment_arms(planar):
    """The whole pipeline on the OpenSim arm: posture data and A(q) from OpenSim, limits (0, F_max); the same
    polytopes as a constant Actuation of OpenSim's A at each posture."""
    from manipulability import Actuation, polytopes_from_data

    arm = planar.arm("hand", task="planar", gravity=(0.0, 0.0, 0.0))
    q = _postures(planar, 3, seed=11)
    data = arm.posture_data(q)
    batch = polytopes_from_data(data, planar.actuation(arm), "MFE")
    A = planar.muscle_moment_arms(q)
    for k in range(3):
        one = polytopes_from_data(data.subset([k]), Actuation(A[k], planar.limits), "MFE")
        np.testing.assert_allclose(batch.volume[k], one.volume[0], rtol=1e-12)
        np.testing.assert_allclose(batch.inradius[k], one.inradius[0], rtol=1e-12)
    assert np.all(batch.volume > 0)


@needs_opensim
def test_a_model_closes_its_child_pipes_when_dropped():
    """The OpenSim child's stdout pipe was left to the garbage collector: its ResourceWarning, raised while a later
    study of the same batch worker ran, became a note of that study (a sizing study's report gained 'ResourceWarning:
    unclosed file')."""
    import gc
    import warnings

    model = OsimModel(PLANAR_OSIM)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        del model
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)]
