"""Direct alignment (CPI eq. 112-122) on rendered stereo pairs with exact relative poses, and its
Jacobian (eq. 121) and residual variance (eq. 114-115) against finite differences."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _direct_scene import body_pose, make_renderer, models, stereo_images
from scipy.stats import chi2

from vinkit.errors import VinkitError
from vinkit.geometry import Exp, Log, T_inv, make_T
from vinkit.vision.direct import (
    AlignConfig,
    DepthConfig,
    QueryFrame,
    StereoRig,
    align,
    make_keyframe,
)
from vinkit.vision.direct.alignment import _evaluate, _evaluate_numpy, residual_variance
from vinkit.vision.direct.stereo import PYR_NOISE_GAIN, KeyframeLevel, Pinhole, bilinear


@pytest.fixture(scope="module")
def scene():
    renderer = make_renderer()
    return renderer, StereoRig(*models(renderer))


def _smooth_level(rng):
    """An intensity ramp (bilinear interpolation and central differences exact on it, so the
    chain of eq. 121 / 115 is checked alone) and random 3-D points in front of it."""
    cam = Pinhole(200.0, 80.0, 60.0, 160, 120)
    v, u = np.mgrid[0:120, 0:160]
    img = (40.0 + 0.9 * u + 0.6 * v).astype(np.float32)
    uv = np.column_stack([rng.uniform(30, 130, 200), rng.uniform(25, 95, 200)])
    z = rng.uniform(1.5, 3.0, 200)
    pts = np.column_stack([(uv[:, 0] - cam.cu) / cam.f * z, (uv[:, 1] - cam.cv) / cam.f * z, z])
    d = cam.f * 0.11 / z
    kl = KeyframeLevel(cam, uv, pts, rng.uniform(0, 255, 200), d, np.full(200, 0.04), 2.0, img)
    return kl, QueryFrame(img, 1).levels[0]


def test_eq121_jacobian_matches_finite_differences_of_the_residual():
    rng = np.random.default_rng(0)
    kl, q = _smooth_level(rng)
    R, p = Exp(np.array([0.01, -0.02, 0.015])), np.array([0.02, -0.01, 0.03])
    cfg = AlignConfig()
    ev = _evaluate(kl, q, R, p, cfg, True)
    eps = 1e-6
    num = np.zeros((len(ev.e), 6))
    for i in range(6):
        d = eps * np.eye(6)[i]
        ep = _evaluate(kl, q, R @ Exp(d[:3]), p + d[3:], cfg, False).e
        em = _evaluate(kl, q, R @ Exp(-d[:3]), p - d[3:], cfg, False).e
        num[:, i] = (ep - em) / (2 * eps)
    ok = ev.valid
    assert ok.sum() > 150
    rel = np.linalg.norm(ev.J[ok] - num[ok], axis=1) / np.linalg.norm(num[ok], axis=1)
    assert np.max(rel) < 1e-5


def test_compiled_evaluation_equals_the_array_form_with_pixels_out_of_view():
    rng = np.random.default_rng(3)
    kl, q = _smooth_level(rng)
    cfg = AlignConfig()
    # a pose that moves part of the pixels out of the image (and one behind the camera)
    kl = dataclasses.replace(kl, points=np.vstack([kl.points[:-1], [[0.0, 0.0, -1.0]]]))
    for R, p in ((Exp(np.array([0.01, -0.02, 0.015])), np.array([0.02, -0.01, 0.03])),
                 (Exp(np.array([0.0, 0.25, 0.0])), np.array([0.3, 0.0, 0.0]))):
        a, b = _evaluate(kl, q, R, p, cfg, True), _evaluate_numpy(kl, q, R, p, cfg, True)
        assert 0 < a.valid.sum() < len(a.valid) and np.array_equal(a.valid, b.valid)
        assert a.cost == pytest.approx(b.cost, rel=1e-12)
        for name in ("e", "v", "w", "J", "var"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-10, atol=1e-12, err_msg=name)


def test_eq115_disparity_derivative_matches_finite_differences():
    rng = np.random.default_rng(1)
    kl, q = _smooth_level(rng)
    R, p = Exp(np.array([0.02, 0.01, -0.01])), np.array([0.05, 0.0, -0.02])
    cfg = AlignConfig()
    ev = _evaluate(kl, q, R, p, cfg, False)
    eps = 1e-5

    def with_d(d):
        z = kl.cam.f * 0.11 / d
        pts = kl.points / kl.points[:, 2:3] * z[:, None]
        return _evaluate(KeyframeLevel(kl.cam, kl.uv, pts, kl.intensity, d, kl.var_disparity, kl.sigma_int, kl.image),
                         q, R, p, cfg, False).e

    de_dd = (with_d(kl.disparity + eps) - with_d(kl.disparity - eps)) / (2 * eps)
    # sigma_r^2 - 2 sigma_int^2 = (de/dd)^2 sigma_d^2 (eq. 114); gH from the analytic chain
    pQ = (kl.points - p) @ R
    s = bilinear(q, kl.cam.f * pQ[:, 0] / pQ[:, 2] + kl.cam.cu, kl.cam.f * pQ[:, 1] / pQ[:, 2] + kl.cam.cv)
    iz = 1 / pQ[:, 2]
    gH = np.column_stack([kl.cam.f * s[:, 1] * iz, kl.cam.f * s[:, 2] * iz,
                          -kl.cam.f * (s[:, 1] * pQ[:, 0] + s[:, 2] * pQ[:, 1]) * iz ** 2])
    var = residual_variance(gH, R, kl)
    ok = ev.valid
    an = np.sqrt((var - 2 * kl.sigma_int ** 2) / kl.var_disparity)
    rel = np.abs(an[ok] - np.abs(de_dd[ok])) / np.maximum(np.abs(de_dd[ok]), 1e-3)
    assert np.max(rel) < 1e-4


def _pair(renderer, rig, rng, max_deg=10.0, max_m=0.3):
    R_WB, p_WB = body_pose(rng)
    L, Rt = stereo_images(renderer, R_WB, p_WB, rng)
    ax = rng.normal(size=3)
    R2 = R_WB @ Exp(np.radians(rng.uniform(0, max_deg)) * ax / np.linalg.norm(ax))
    tr = rng.normal(size=3)
    tr *= rng.uniform(0.02, max_m) / np.linalg.norm(tr)
    p2 = p_WB + R_WB @ tr
    Q, _ = stereo_images(renderer, R2, p2, rng)
    T_KQ = T_inv(make_T(R_WB, p_WB) @ rig.T_BR) @ make_T(R2, p2) @ rig.T_BR
    return L, Rt, Q, T_KQ


def _errors(a, T):
    """Rotation [deg] and translation [m] error, and the error vector of eq. 122's parameterization."""
    d = np.r_[Log(T[:3, :3].T @ a.R_KQ), a.p_KQ - T[:3, 3]]
    return np.degrees(np.linalg.norm(d[:3])), np.linalg.norm(d[3:]), d


def _within(rot_deg, trans_m, T, baseline):
    """0.2 deg, and 1 % of the motion's translation (of the stereo baseline for shorter motions:
    the absolute floor of a stereo depth map)."""
    return rot_deg < 0.2 and trans_m < 0.01 * max(np.linalg.norm(T[:3, 3]), baseline)


def test_half_resolution_pairs_from_identity_align_or_fail_the_photometric_test(scene):
    """Motions up to 10 deg / 0.3 m, no initial guess: each alignment is accurate or is flagged."""
    renderer, rig = scene
    rng = np.random.default_rng(11)
    flagged = 0
    for _ in range(12):
        L, Rt, Q, T = _pair(renderer, rig, rng)
        kf = make_keyframe(*rig.rectify(L, Rt), rig.intrinsics, rig.baseline, DepthConfig())
        a = align(kf, QueryFrame(rig.rectify(Q)[0], 4), np.eye(3), np.zeros(3))
        rot, trans, _ = _errors(a, T)
        if a.ok and a.inlier_fraction >= 0.5:
            assert rot < 0.2 and trans < 0.03 * max(np.linalg.norm(T[:3, 3]), rig.baseline), (rot, trans)
        else:
            flagged += 1
    assert flagged <= 3


def test_a_coarse_level_without_pixels_is_skipped_and_a_finest_one_without_them_fails(scene):
    """A far scene leaves the coarsest level with no disparity above ``min_disparity``: the
    alignment goes on at the finer levels (it was flagged as failed, and udel_gore lost vision for
    4 s where the scene was 9-21 m away); without pixels at the finest level it fails."""
    renderer, rig = scene
    rng = np.random.default_rng(12)
    L, Rt, Q, T = _pair(renderer, rig, rng)
    kf = make_keyframe(*rig.rectify(L, Rt), rig.intrinsics, rig.baseline, DepthConfig())
    R0, p0 = T[:3, :3] @ Exp(np.radians(0.3) * np.ones(3) / np.sqrt(3)), T[:3, 3] + 0.005
    query = QueryFrame(rig.rectify(Q)[0], 4)

    def few(kl):
        return dataclasses.replace(kl, uv=kl.uv[:5], points=kl.points[:5], intensity=kl.intensity[:5],
                                   disparity=kl.disparity[:5], var_disparity=kl.var_disparity[:5])

    coarse_empty = dataclasses.replace(kf, levels=kf.levels[:-1] + [few(kf.levels[-1])])
    a = align(coarse_empty, query, R0, p0)
    rot, trans, _ = _errors(a, T)
    assert a.ok and _within(rot, trans, T, rig.baseline), (rot, trans)
    fine_empty = dataclasses.replace(kf, levels=[few(kf.levels[0])] + kf.levels[1:])
    assert not align(fine_empty, query, R0, p0).ok


@pytest.mark.slow
def test_full_resolution_pairs_within_0_2_deg_and_1_percent_and_eq122_nees_in_band():
    """50 rendered EuRoC-resolution pairs, motions up to 10 deg / 0.3 m, started where an IMU
    prediction would start them (truth off by ~1 deg, ~3 cm): every estimate within 0.2 deg and 1 %,
    and the mean NEES of eq. 122 (6 dof) within its two-sided 95 % band."""
    renderer = make_renderer(full=True)
    rig = StereoRig(*models(renderer))
    rng = np.random.default_rng(2024)
    nees, worst = [], (0.0, 0.0)
    n = 50
    for _ in range(n):
        L, Rt, Q, T = _pair(renderer, rig, rng)
        kf = make_keyframe(*rig.rectify(L, Rt), rig.intrinsics, rig.baseline, DepthConfig())
        R0 = T[:3, :3] @ Exp(rng.normal(0, np.radians(1.0) / np.sqrt(3), 3))
        p0 = T[:3, 3] + rng.normal(0, 0.03 / np.sqrt(3), 3)
        a = align(kf, QueryFrame(rig.rectify(Q)[0], 4), R0, p0)
        rot, trans, d = _errors(a, T)
        worst = (max(worst[0], rot), max(worst[1], trans / max(np.linalg.norm(T[:3, 3]), rig.baseline)))
        assert a.ok and _within(rot, trans, T, rig.baseline), (rot, trans, np.linalg.norm(T[:3, 3]))
        nees.append(d @ np.linalg.solve(a.cov, d))
    lo, hi = chi2.ppf([0.025, 0.975], 6 * n) / n
    print(f"\nworst rot {worst[0]:.4f} deg, worst trans {100 * worst[1]:.3f} %; NEES mean {np.mean(nees):.2f} "
          f"(band {lo:.2f}-{hi:.2f}), median {np.median(nees):.2f}")
    assert lo < np.mean(nees) < hi


def test_stereo_pair_of_different_sizes_is_a_clear_error(scene):
    renderer, rig = scene
    left, right = models(renderer)
    with pytest.raises(VinkitError, match="same resolution"):
        StereoRig(left, dataclasses.replace(right, resolution=(320, 200)))
    img = np.zeros((240, 376), np.uint8)
    with pytest.raises(VinkitError, match="right image is"):
        rig.rectify(img, np.zeros((200, 320), np.uint8), source="frame 3")


def test_eq117_disparity_variance_holds_at_every_pyramid_level(scene):
    """Keyframe disparities against the renderer's exact depth: normalized by eq. 117's variance
    (with each level's noise from its stereo match residuals, ``level_noise``) their robust std
    is within 50 % of 1 at every level, also where the white-noise value of ``pyrDown`` is far too
    small (2x and 10x at levels 1 and 2 here, which would give robust stds of ~3 and ~12)."""
    renderer, rig = scene
    rng = np.random.default_rng(5)
    T_CR = T_inv(rig.left.T_BC) @ rig.T_BR
    K = rig.intrinsics
    z = {lv: [] for lv in range(3)}
    white = {}
    for _ in range(3):
        R_WB, p_WB = body_pose(rng)
        kf = make_keyframe(*rig.rectify(*stereo_images(renderer, R_WB, p_WB, rng)), K, rig.baseline, DepthConfig())
        R_WC, p_WC = renderer.camera_pose(0, R_WB, p_WB)
        for lv in z:
            kl = kf.levels[lv]
            u0, v0 = ((kl.uv + 0.5) * 2 ** lv - 0.5).T  # level-0 rectified pixels
            ray = np.column_stack([(u0 - K.cu) / K.f, (v0 - K.cv) / K.f, np.ones(len(u0))])
            P_W = renderer.world_points(0, R_WC, p_WC, rig.left.project(ray @ T_CR[:3, :3].T))
            P_R = ((P_W - p_WC) @ R_WC - T_CR[:3, 3]) @ T_CR[:3, :3]
            err = (kl.disparity - kl.cam.f * rig.baseline / P_R[:, 2]) / np.sqrt(kl.var_disparity)
            z[lv].append(err[np.isfinite(err)])
            white[lv] = kl.sigma_int / (2.0 * PYR_NOISE_GAIN ** lv)
    out = {}
    for lv, parts in z.items():
        robust_std = 1.4826 * np.median(np.abs(np.concatenate(parts)))
        print(f"level {lv}: normalized disparity error robust std {robust_std:.2f}, noise {white[lv]:.2f}x white")
        out[lv] = robust_std
    for lv, s in out.items():
        assert 0.7 < s < 1.5, (lv, s)
