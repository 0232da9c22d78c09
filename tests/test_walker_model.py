"""Walker models: anthropometry, Lagrangian dynamics, contact kinematics, URDF round trip."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from toe_opt.model.anthropometry import G, Anthropometry
from toe_opt.model.urdf import to_urdf
from toe_opt.model.walker import Walker

MODELS = ('7link', '9link')


@pytest.fixture(scope='module', params=MODELS)
def walker(request):
    return Walker(Anthropometry.from_subject(1.83, 80.0, request.param))


def _random_state(w, seed=0):
    rng = np.random.default_rng(seed)
    q = w.standing_pose() + rng.uniform(-0.4, 0.4, w.nq)
    dq = rng.uniform(-1.5, 1.5, w.nq)
    return q, dq


def test_table1_values():
    p7 = Anthropometry.from_subject(1.83, 80.0, '7link')
    p9 = Anthropometry.from_subject(1.83, 80.0, '9link')
    assert p7.hat_length == pytest.approx(0.47 * 1.83) and p7.hat_mass == pytest.approx(54.24)
    assert p7.thigh_length == pytest.approx(0.245 * 1.83) and p7.thigh_mass == pytest.approx(8.0)
    assert p7.shank_length == pytest.approx(0.246 * 1.83) and p7.shank_mass == pytest.approx(4.88)
    assert p7.foot_length == 0.28 and p9.foot_length + p9.toe_length == pytest.approx(0.28)
    assert p7.foot_mass == pytest.approx(0.0145 * 80 + 1.065)
    assert p9.foot_mass + p9.toe_mass == pytest.approx(p7.foot_mass)   # same boot
    assert p7.total_mass == pytest.approx(p9.total_mass)
    assert Anthropometry.from_subject(1.7, 75, ankle_from_heel=0.05).ankle_from_heel == 0.05
    for bad in (dict(height_m=0.5), dict(mass_kg=500), dict(model='5link')):
        with pytest.raises(ValueError):
            Anthropometry.from_subject(**{'height_m': 1.8, 'mass_kg': 80, **bad})


def test_standing_statics(walker):
    q = walker.standing_pose()
    h = np.array(walker.bias(q, np.zeros(walker.nq))).ravel()
    assert h[1] == pytest.approx(walker.p.total_mass * G, rel=1e-12)   # weight on z
    assert h[0] == pytest.approx(0.0, abs=1e-12)
    for s in 'rl':
        for n in ('heel', 'mtp', 'toe'):
            phi = np.array(walker.contact(s, n)(q, np.zeros(walker.nq))[0]).ravel()
            assert phi[1] == pytest.approx(0.0, abs=1e-12)
    heel = np.array(walker.contact('r', 'heel')(q, 0 * q)[0]).ravel()
    toe = np.array(walker.contact('r', 'toe')(q, 0 * q)[0]).ravel()
    assert toe[0] - heel[0] == pytest.approx(0.28)


def test_mass_matrix_symmetric_positive_definite(walker):
    q, _ = _random_state(walker, 1)
    M = np.array(walker.mass_matrix(q))
    assert np.allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0
    assert M[0, 0] == pytest.approx(walker.p.total_mass) and M[1, 1] == pytest.approx(M[0, 0])


def test_passive_flight_conserves_energy(walker):
    """Integrate the unactuated, contact-free dynamics: total energy must stay constant."""
    q, dq = _random_state(walker, 2)
    e0 = sum(float(v) for v in walker.energy(q, dq))
    dt, u = 1e-3, np.zeros(walker.nu)

    def f(x):
        return np.concatenate([x[walker.nq:], walker.forward_dynamics(x[:walker.nq],
                                                                      x[walker.nq:], u)])
    x = np.concatenate([q, dq])
    for _ in range(300):                      # RK4, 0.3 s
        k1 = f(x); k2 = f(x + dt / 2 * k1); k3 = f(x + dt / 2 * k2); k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    e1 = sum(float(v) for v in walker.energy(x[:walker.nq], x[walker.nq:]))
    assert abs(e1 - e0) < 1e-6 * abs(e0) + 1e-6
    com_dz = float(walker.com(x[:walker.nq])[1]) - float(walker.com(q)[1])
    assert com_dz < 0      # it falls


def test_contact_jacobian_and_jdot_by_finite_differences(walker):
    q, dq = _random_state(walker, 3)
    eps = 1e-6
    for s in 'rl':
        for n in ('heel', 'mtp', 'toe'):
            fn = walker.contact(s, n)
            phi, J, jd = (np.array(v) for v in fn(q, dq))
            Jfd = np.column_stack([(np.array(fn(q + eps * e, dq)[0]) -
                                    np.array(fn(q - eps * e, dq)[0])).ravel() / (2 * eps)
                                   for e in np.eye(walker.nq)])
            assert np.allclose(J, Jfd, atol=1e-7)
            # d/dt (J dq) along q(t) = q + t dq with dq constant gives Jdot dq
            jdfd = (np.array(fn(q + eps * dq, dq)[1]) @ dq -
                    np.array(fn(q - eps * dq, dq)[1]) @ dq) / (2 * eps)
            assert np.allclose(jd.ravel(), jdfd.ravel(), atol=1e-5)


def test_relabel_swaps_legs(walker):
    R = walker.relabel()
    q, _ = _random_state(walker, 4)
    qs = R @ q
    assert np.allclose(R @ R, np.eye(walker.nq))
    for name in walker.joint_names:
        other = ('l' if name[0] == 'r' else 'r') + name[1:]
        assert qs[walker.index(name)] == q[walker.index(other)]
    a = np.array(walker.contact('r', 'toe')(q, 0 * q)[0]).ravel()
    b = np.array(walker.contact('l', 'toe')(qs, 0 * q)[0]).ravel()
    assert np.allclose(a, b)


def _urdf_fk(urdf: str, q: dict[str, float]):
    """Independent planar FK from the URDF text: link name -> (x, z, angle)."""
    root = ET.fromstring(urdf)
    joints = {j.find('child').get('link'): j for j in root.findall('joint')}
    cache = {'world': (0.0, 0.0, 0.0)}

    def pose(link):
        if link in cache:
            return cache[link]
        j = joints[link]
        px, pz, pa = pose(j.find('parent').get('link'))
        ox, _, oz = (float(v) for v in j.find('origin').get('xyz').split())
        x = px + math.cos(pa) * ox - math.sin(pa) * oz
        z = pz + math.sin(pa) * ox + math.cos(pa) * oz
        a = pa
        kind, name = j.get('type'), j.get('name')
        if kind == 'prismatic':
            ax = [float(v) for v in j.find('axis').get('xyz').split()]
            x += q[name] * ax[0]
            z += q[name] * ax[2]
        elif kind == 'revolute':
            assert j.find('axis').get('xyz') == '0 -1 0'
            a += q[name]
        cache[link] = (x, z, a)
        return cache[link]

    return root, pose


def test_urdf_round_trip(walker):
    urdf = to_urdf(walker)
    q, _ = _random_state(walker, 5)
    root, pose = _urdf_fk(urdf, dict(zip(walker.coord_names, q)))
    masses = sum(float(l.find('inertial/mass').get('value'))
                 for l in root.findall('link') if l.find('inertial') is not None)
    assert masses == pytest.approx(walker.p.total_mass, rel=1e-6)
    revolute = [j.get('name') for j in root.findall('joint') if j.get('type') == 'revolute']
    assert revolute == ['pitch'] + [n for s in 'rl' for n in walker.joint_names if n[0] == s]
    for s in 'rl':
        for n in ('heel', 'mtp', 'toe'):
            x, z, _ = pose(f'{s}_{n}')
            phi = np.array(walker.contact(s, n)(q, 0 * q)[0]).ravel()
            assert (x, z) == pytest.approx(tuple(phi), abs=1e-5)
        knee = root.find(f".//joint[@name='{s}_knee']/origin").get('xyz').split()
        assert -float(knee[2]) == pytest.approx(walker.p.thigh_length, abs=1e-6)
    # the URDF's COM equals the model's
    com = np.zeros(2)
    for l in root.findall('link'):
        if l.find('inertial') is None:
            continue
        m = float(l.find('inertial/mass').get('value'))
        ox, _, oz = (float(v) for v in l.find('inertial/origin').get('xyz').split())
        x, z, a = pose(l.get('name'))
        com += m * np.array([x + math.cos(a) * ox - math.sin(a) * oz,
                             z + math.sin(a) * ox + math.cos(a) * oz])
    assert com / masses == pytest.approx(np.array(walker.com(q)).ravel(), abs=1e-5)
