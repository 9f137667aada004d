"""Property-based tests (hypothesis): reciprocity and passivity of coupled receptances."""

import os

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import test_coupling_lumped as lm
from coupling import Assembly

# COUPLING_EXAMPLES=400 pytest ... for a longer search than the CI default
SETTINGS = settings(max_examples=int(os.environ.get("COUPLING_EXAMPLES", 30)), deadline=None)


@st.composite
def systems(draw, gyroscopic: bool):
    """A random chain of 2-3 lumped substructures with random joints and frames, and frequencies."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n_subs = draw(st.integers(2, 3))
    subs = [
        lm.random_lumped(rng, f"S{i}", draw(st.integers(1, 2)), grounded=draw(st.booleans()),
                         gyroscopic=gyroscopic and i == 0)
        for i in range(n_subs)
    ]
    joints = []
    for i in range(n_subs - 1):
        kind = draw(st.sampled_from(["rigid", "flexible", "rigid-translations"]))
        Ra = lm.random_rotation(rng) if draw(st.booleans()) else None
        Rb = lm.random_rotation(rng) if draw(st.booleans()) else None
        dirs = [0, 1, 2] if kind == "rigid-translations" else None
        a = (i, subs[i].points[-1], dirs, Ra)
        b = (i + 1, subs[i + 1].points[0], dirs, Rb)
        if kind == "flexible":
            K = lm.random_spring(rng)
            joints.append(lm.RefJoint(a, b, K, draw(st.floats(1e-5, 1e-3)) * K))
        else:
            joints.append(lm.RefJoint(a, b))
    if draw(st.booleans()):  # a flexible ground mount on the last substructure
        K = lm.random_spring(rng)
        joints.append(lm.RefJoint((n_subs - 1, subs[-1].points[-1], None, None), None, K, 1e-4 * K))
    freqs = np.array(draw(st.lists(st.floats(5.0, 2000.0), min_size=1, max_size=4)))
    return subs, joints, freqs


def coupled(subs, joints, freqs):
    asm = Assembly([s.substructure(freqs) for s in subs],
                   [lm.engine_connection(subs, j, name=f"J{i}") for i, j in enumerate(joints)],
                   allow_shared_dofs=True)  # a one-point substructure may be joined twice
    dofs = [(s.name, None) for s in subs]
    return asm.receptance(dofs, dofs)


@SETTINGS
@given(systems(gyroscopic=False))
def test_reciprocity_without_gyroscopic_terms(system):
    Y = coupled(*system)
    assert lm.rel_err(np.swapaxes(Y, -1, -2), Y) < 1e-9


@SETTINGS
@given(systems(gyroscopic=True))
def test_passivity_of_damped_systems(system):
    """Re(i w H) is positive semi-definite (driving points included), gyroscopic or not."""
    subs, joints, freqs = system
    Y = coupled(subs, joints, freqs)
    mobility = 1j * 2 * np.pi * freqs[:, None, None] * Y
    hermitian = 0.5 * (mobility + np.conj(np.swapaxes(mobility, -1, -2)))
    scale = np.abs(mobility).max(axis=(-1, -2))
    assert np.all(np.diagonal(mobility, axis1=-2, axis2=-1).real >= -1e-10 * scale[:, None])
    assert np.all(np.linalg.eigvalsh(hermitian).min(axis=-1) >= -1e-10 * scale)


@SETTINGS
@given(systems(gyroscopic=True))
def test_random_systems_match_reference(system):
    subs, joints, freqs = system
    Yref, _ = lm.reference(subs, joints, freqs)
    assert lm.rel_err(coupled(subs, joints, freqs), Yref) < 1e-9
