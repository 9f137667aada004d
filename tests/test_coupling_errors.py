"""Bad input gives a clear CouplingError naming the field and the expected form."""

import numpy as np
import pytest

from coupling import Assembly, Connection, CouplingError, Substructure, point_labels, rotation_z

F = np.array([10.0, 20.0, 30.0])


def body(name, point="c", f=F, mass=2.0):
    M = np.diag([mass] * 3 + [0.1] * 3)
    return Substructure.from_matrices(name, f, point_labels(point), M, 1e4 * np.eye(6), 1.0 * np.eye(6))


def test_non_finite_receptance_names_the_substructure():
    Y = body("A").receptance.copy()
    Y[0, 1, 1] = np.inf
    with pytest.raises(CouplingError, match=r"substructure 'A'.*inf or NaN.*0?10 Hz"):
        Substructure("A", F, Y, point_labels("c"))


def test_free_body_at_zero_hz_raises():
    M = np.diag([2.0] * 3 + [0.1] * 3)
    with pytest.raises(CouplingError, match=r"substructure 'free'.*singular.*0 Hz"):
        Substructure.from_matrices("free", [0.0, 10.0], point_labels("c"), M, np.zeros((6, 6)))


@pytest.mark.parametrize(
    "Y, labels, match",
    [
        (np.zeros((3, 6, 6)), point_labels("c")[:5], r"shape \(\.\.\., F, n, n\)"),
        (np.zeros((6, 6)), point_labels("c"), r"shape \(\.\.\., F, n, n\)"),
        (np.zeros((3, 2, 2)), ["c+UX", "c+UX"], "occurs more than once"),
        (np.zeros((3, 1, 1)), ["cUX"], "point\\+DIR"),
        (np.zeros((3, 1, 1)), ["c+UW"], "DIR in UX"),
        (np.zeros((3, 1, 1)), "c+UX", "sequence of labels"),
    ],
)
def test_bad_substructure_arrays(Y, labels, match):
    with pytest.raises(CouplingError, match=match):
        Substructure("A", F, Y, labels)


def test_bad_frequency_grid():
    with pytest.raises(CouplingError, match="frequency_hz must be a non-empty 1-D"):
        Substructure("A", [[1.0]], np.zeros((1, 1, 1)), ["c+UX"])


def test_mismatched_grids():
    with pytest.raises(CouplingError, match="frequency grid differs"):
        Assembly([body("A"), body("B", f=F * 1.01)], [])
    with pytest.raises(CouplingError, match="has 2 frequency samples"):
        Assembly([body("A"), body("B", f=F[:2])], [])


def test_unknown_labels_and_substructures():
    A, B = body("A"), body("B")
    with pytest.raises(CouplingError, match="unknown DOF label.*'x\\+UX'"):
        Assembly([A, B], [Connection(("A", "x"), ("B", "c"))])
    with pytest.raises(CouplingError, match="unknown substructure 'C'"):
        Assembly([A, B], [Connection(("A", "c"), ("C", "c"))])
    asm = Assembly([A, B], [Connection(("A", "c"), ("B", "c"))])
    with pytest.raises(CouplingError, match="outputs: unknown substructure"):
        asm.receptance(("Z", "c"), ("A", "c"))
    with pytest.raises(CouplingError, match="unknown DOF label"):
        asm.receptance(("A", "c+RX"), ("A", "q"))
    with pytest.raises(CouplingError, match=r"inputs: expected \(substructure name"):
        asm.receptance(("A", "c"), "A")


def test_duplicate_names_and_dofs():
    A, B = body("A"), body("B")
    with pytest.raises(CouplingError, match="name 'A' used twice"):
        Assembly([A, A], [])
    with pytest.raises(CouplingError, match="occurs more than once"):
        Connection(("A", ["c+UX", "c+UX"]), ("B", ["c+UX", "c+UY"]))
    with pytest.raises(CouplingError, match="also in connection"):
        Assembly([A, B], [Connection(("A", "c"), ("B", "c")), Connection.to_ground(("A", "c+UZ"))])
    with pytest.raises(CouplingError, match="twice in this connection"):
        Assembly([A], [Connection(("A", ["c+UX"]), ("A", ["c+UX"]))])
    with pytest.raises(CouplingError, match="name 'j' used twice"):
        Assembly([A, B], [Connection(("A", "c+UX"), ("B", "c+UX"), name="j"),
                          Connection(("A", "c+UY"), ("B", "c+UY"), name="j")])
    # automatic names are made unique
    asm = Assembly([A, B], [Connection(("A", "c+UX"), ("B", "c+UX")), Connection(("A", "c+UY"), ("B", "c+UY"))])
    assert list(asm.connections) == ["A-B", "A-B#2"]


def test_connection_shapes_and_frames():
    with pytest.raises(CouplingError, match="side a has 6 DOFs, side b 3"):
        Connection(("A", "c"), ("B", ["c+UX", "c+UY", "c+UZ"]))
    with pytest.raises(CouplingError, match=r"stiffness: expected a numeric array of shape \(\.\.\., 6, 6\)"):
        Connection(("A", "c"), ("B", "c"), stiffness=np.eye(3))
    with pytest.raises(CouplingError, match="either stiffness/damping, or impedance"):
        Connection(("A", "c"), ("B", "c"), stiffness=np.eye(6), impedance=np.eye(6))
    with pytest.raises(CouplingError, match="partial triad.*c\\+UZ"):
        Connection(("A", ["c+UX", "c+UY"]), ("B", ["c+UX", "c+UY"]), frame_a=rotation_z(0.1))
    with pytest.raises(CouplingError, match="partial 6-DOF group"):
        Connection(("A", ["c+UX", "c+UY", "c+UZ"]), ("B", ["c+UX", "c+UY", "c+UZ"]), frame_b=np.eye(6))
    with pytest.raises(CouplingError, match="not a proper rotation"):
        Connection(("A", "c"), ("B", "c"), frame_a=2 * np.eye(3))
    with pytest.raises(CouplingError, match="not a proper rotation"):
        Connection(("A", "c"), ("B", "c"), frame_a=-np.eye(3))
    with pytest.raises(CouplingError, match=r"\(\.\.\., 3, 3\) or a 6-DOF transformation"):
        Connection(("A", "c"), ("B", "c"), frame_a=np.eye(4))
    with pytest.raises(CouplingError, match="frame_b given for a ground connection"):
        Connection(("A", "c"), None, frame_b=np.eye(3))
    with pytest.raises(CouplingError, match=r"expected \(substructure name, DOF spec\)"):
        Connection("A", ("B", "c"))


def test_singular_joint_impedance():
    K = np.diag([1e5, 1e5, 1e5, 1e3, 1e3, 0.0])  # no spring about z
    with pytest.raises(CouplingError, match="connection 'A-B'.*singular"):
        Assembly([body("A"), body("B")], [Connection(("A", "c"), ("B", "c"), stiffness=K)])
    with pytest.raises(CouplingError, match="frequency axis .* expected 1 or F=3"):
        Assembly([body("A"), body("B")], [Connection(("A", "c"), ("B", "c"), impedance=np.ones((5, 6, 6)))])


def test_batch_and_force_shapes():
    A, B = body("A"), body("B")
    YA = np.broadcast_to(A.receptance, (2,) + A.receptance.shape)
    A2 = Substructure("A", F, YA, A.dof_labels)
    with pytest.raises(CouplingError, match="batch dimensions do not broadcast.*substructure 'A': \\(2,\\)"):
        Assembly([A2, B], [Connection(("A", "c"), ("B", "c"), frame_a=rotation_z(np.zeros(3)))])
    asm = Assembly([A, B], [Connection(("A", "c"), ("B", "c"))])
    with pytest.raises(CouplingError, match=r"forces: expected shape \(\.\.\., F=3 or 1, 6\)"):
        asm.response(np.ones(5), ("A", "c"), ("B", "c"))
    with pytest.raises(CouplingError, match=r"forces\[:, None, :\]"):
        asm.response(np.ones((4, 6)), ("A", "c"), ("B", "c"))
    with pytest.raises(CouplingError, match="forces: contains inf"):
        asm.response(np.full(6, np.nan), ("A", "c"))


def test_singular_interface_error_names_dofs():
    """Joining the same pair twice (both rigid) is redundant: the message lists the interface DOFs."""
    A, B = body("A"), body("B")
    conns = [Connection(("A", "c+UX"), ("B", "c+UX"), name="first"),
             Connection(("A", "c+UX"), ("B", "c+UX"), name="second")]
    asm = Assembly([A, B], conns, allow_shared_dofs=True)
    with pytest.raises(CouplingError, match=r"redundant.*first:c\+UX.*second:c\+UX|redundant.*second:c\+UX.*first:c\+UX"):
        asm.receptance(("A", "c"), ("A", "c"))


def test_from_frf_hook():
    class Frf:
        frequency_hz = F
        H = body("A").receptance
        dof_labels = np.array([b"c+UX", b"c+UY", b"c+UZ", b"c+RX", b"c+RY", b"c+RZ"])

    sub = Substructure.from_frf("plate", Frf())
    assert sub.dof_labels[0] == "c+UX" and sub.name == "plate"
    with pytest.raises(CouplingError, match="lacks attribute.*H"):
        Substructure.from_frf("plate", object())
