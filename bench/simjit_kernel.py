"""STUDY (issue 13), not used by the package: the simulator's per-step physics as one numba kernel.

One call of :func:`core_step` does, for every row (run) of the packed arrays, what one step of
``ductam_logs.sim.runner.run_raw`` does between the estimator's delivery of a Vicon residual and
the recording: the attitude estimate ``R (I + hat(delta))``, the controller (Sec. III; the outer
loop when ``outer``), the actuators (lag, dead band, thrust, noise gain), the wrench (Eq. 1, 3,
4), the rigid body (Eq. 5-6, renormalized when ``renorm``), the IMU sample and the estimator's
prediction. Every operation is written in the order numpy evaluates it in the package, so the
results are meant to be bit-identical (checked by bench/simjit.py ``check``):

* numpy's stacked 3x3 ``matmul`` goes through OpenBLAS, whose kernel on this machine (AVX2 +
  FMA) computes ``c_ij = fma(a_i2, b_2j, fma(a_i1, b_1j, a_i0 b_0j))``; the kernel does the
  same with LLVM's ``llvm.fma.f64`` (an intrinsic, exact, not fastmath);
* ``np.maximum`` / ``np.minimum`` return the second argument on ties (signed zeros) and
  propagate NaN; ``np.sign(-0.0)`` is +0.0 (``_mx``, ``_mn``, ``_sign``);
* sin, cos, sqrt: the same libm / IEEE results as numpy's (checked).

Layout of the packed arrays (columns): see ``X_*`` / ``U_*`` / ``C_*`` below. With the
environment variable ``NUMBA_DISABLE_JIT=1`` the same source runs as plain Python on lists
(the "scalar floats" study), where ``fma`` falls back to ``a * b + c`` (NOT exact: Python 3.11
has no ``math.fma``), so that variant is for timing only.
"""

from __future__ import annotations

import math

from numba import config, njit
from simjit_layout import (
    C_ALPHA,
    C_CD,
    C_DALPHA,
    C_DEAD,
    C_DH,
    C_DMAX,
    C_DPULLK,
    C_DPUSHK,
    C_DT,
    C_EKP,
    C_EKV,
    C_G,
    C_GYRO,
    C_IDLE,
    C_ILIM,
    C_J,
    C_KP,
    C_KV,
    C_LIM,
    C_MASS,
    C_MSTD,
    C_NKR,
    C_PULL,
    C_PUSH,
    C_RK,
    C_RKD,
    C_RKI,
    C_RKP,
    C_RLIM,
    C_RMAX,
    C_SCALE,
    C_TANT,
    C_THI,
    C_TLO,
    C_WIDTH,
    U_ANOISE,
    U_ERR,
    U_GAIN,
    U_GBIAS,
    U_GF,
    U_GNOISE,
    U_GT,
    U_MXI,
    U_WIDTH,
    X_ACC,
    X_AD,
    X_ADUCT,
    X_AQ,
    X_CMD,
    X_DFILT,
    X_EP,
    X_EV,
    X_FB,
    X_FRAC,
    X_GYRO,
    X_P,
    X_PERR,
    X_R,
    X_RHAT,
    X_RINT,
    X_ROTR,
    X_RPM,
    X_THRUST,
    X_UDUCT,
    X_V,
    X_W,
    X_WIDTH,
    X_Z,
)

__all__ = ["C_WIDTH", "U_ERR", "U_GAIN", "U_WIDTH", "X_R", "X_WIDTH", "core_step", "run_chunk"]

if config.DISABLE_JIT:
    def fma(a: float, b: float, c: float) -> float:
        """NOT exact (timing only): Python 3.11 has no math.fma."""
        return a * b + c
else:
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def fma(typingctx, a, b, c):  # type: ignore[no-untyped-def]
        """``a * b + c`` rounded once (LLVM's llvm.fma.f64)."""
        sig = types.float64(types.float64, types.float64, types.float64)

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            dbl = ir.DoubleType()
            fn = cgutils.get_or_insert_function(builder.module,
                                                ir.FunctionType(dbl, [dbl, dbl, dbl]),
                                                "llvm.fma.f64")
            return builder.call(fn, args)

        return sig, codegen


@njit(cache=True)
def _mx(a: float, b: float) -> float:
    """np.maximum: NaN propagates, the second argument on ties."""
    if a > b or a != a:
        return a
    return b


@njit(cache=True)
def _mn(a: float, b: float) -> float:
    """np.minimum: NaN propagates, the second argument on ties."""
    if a < b or a != a:
        return a
    return b


@njit(cache=True)
def _sign(a: float) -> float:
    if a > 0.0:
        return 1.0
    if a < 0.0:
        return -1.0
    if a == 0.0:
        return 0.0
    return a


@njit(cache=True)
def _dot3f(x0: float, x1: float, x2: float, y0: float, y1: float, y2: float) -> float:
    """OpenBLAS's 3-term dot (k ascending, fused)."""
    return fma(x2, y2, fma(x1, y1, x0 * y0))


@njit(cache=True)
def _mm(a, b):  # type: ignore[no-untyped-def]
    """``a @ b`` of row-major 3x3 tuples, as numpy's matmul computes it."""
    return (_dot3f(a[0], a[1], a[2], b[0], b[3], b[6]), _dot3f(a[0], a[1], a[2], b[1], b[4], b[7]),
            _dot3f(a[0], a[1], a[2], b[2], b[5], b[8]),
            _dot3f(a[3], a[4], a[5], b[0], b[3], b[6]), _dot3f(a[3], a[4], a[5], b[1], b[4], b[7]),
            _dot3f(a[3], a[4], a[5], b[2], b[5], b[8]),
            _dot3f(a[6], a[7], a[8], b[0], b[3], b[6]), _dot3f(a[6], a[7], a[8], b[1], b[4], b[7]),
            _dot3f(a[6], a[7], a[8], b[2], b[5], b[8]))


@njit(cache=True)
def _mtm(a, b):  # type: ignore[no-untyped-def]
    """``a.T @ b``."""
    return (_dot3f(a[0], a[3], a[6], b[0], b[3], b[6]), _dot3f(a[0], a[3], a[6], b[1], b[4], b[7]),
            _dot3f(a[0], a[3], a[6], b[2], b[5], b[8]),
            _dot3f(a[1], a[4], a[7], b[0], b[3], b[6]), _dot3f(a[1], a[4], a[7], b[1], b[4], b[7]),
            _dot3f(a[1], a[4], a[7], b[2], b[5], b[8]),
            _dot3f(a[2], a[5], a[8], b[0], b[3], b[6]), _dot3f(a[2], a[5], a[8], b[1], b[4], b[7]),
            _dot3f(a[2], a[5], a[8], b[2], b[5], b[8]))


@njit(cache=True)
def _mmt(a, b):  # type: ignore[no-untyped-def]
    """``a @ b.T``."""
    return (_dot3f(a[0], a[1], a[2], b[0], b[1], b[2]), _dot3f(a[0], a[1], a[2], b[3], b[4], b[5]),
            _dot3f(a[0], a[1], a[2], b[6], b[7], b[8]),
            _dot3f(a[3], a[4], a[5], b[0], b[1], b[2]), _dot3f(a[3], a[4], a[5], b[3], b[4], b[5]),
            _dot3f(a[3], a[4], a[5], b[6], b[7], b[8]),
            _dot3f(a[6], a[7], a[8], b[0], b[1], b[2]), _dot3f(a[6], a[7], a[8], b[3], b[4], b[5]),
            _dot3f(a[6], a[7], a[8], b[6], b[7], b[8]))


@njit(cache=True)
def _outer(x, sp, duct, c):  # type: ignore[no-untyped-def]
    """Eq. 7, 11-13, flatness, Eq. 16 and the duct output stage; held in ``x``."""
    kp0, kp1, kp2 = c[C_KP], c[C_KP], c[C_KP + 1]
    kv0, kv1, kv2 = c[C_KV], c[C_KV], c[C_KV + 1]
    ep0, ep1, ep2 = x[X_EP], x[X_EP + 1], x[X_EP + 2]
    ev0, ev1, ev2 = x[X_EV], x[X_EV + 1], x[X_EV + 2]
    fb0 = kv0 * ((sp[3] + kp0 * (sp[0] - ep0)) - ev0)
    fb1 = kv1 * ((sp[4] + kp1 * (sp[1] - ep1)) - ev1)
    fb2 = kv2 * ((sp[5] + kp2 * (sp[2] - ep2)) - ev2)
    h = math.sqrt(fb0 * fb0 + fb1 * fb1)
    scale = _mn(1.0, c[C_LIM] / _mx(h, 1e-9))
    fb0 *= scale
    fb1 *= scale
    ad0, ad1, ad2 = sp[6] + fb0, sp[7] + fb1, sp[8] + fb2
    ac0, ac1, ac2 = ad0, ad1, ad2 + c[C_G]
    yaw = sp[9]
    cy, sy = math.cos(yaw), math.sin(yaw)
    proj = cy * ac0 + sy * ac1
    a_duct = proj if duct else 0.0
    aq0 = ac0 - cy * a_duct
    aq1 = ac1 - sy * a_duct
    aq2 = ac2
    # attitude_from_acceleration
    b0, b1, b2 = aq0, aq1, _mx(aq2, 0.1)
    h = math.sqrt(b0 * b0 + b1 * b1)
    scale = _mn(1.0, (b2 * c[C_TANT]) / _mx(h, 1e-12))
    b0 *= scale
    b1 *= scale
    nrm = _mx(math.sqrt((b0 * b0 + b1 * b1) + b2 * b2), 1e-12)
    z0, z1, z2 = b0 / nrm, b1 / nrm, b2 / nrm
    y0 = -z2 * sy
    y1 = z2 * cy
    y2 = z0 * sy - z1 * cy
    nrm = _mx(math.sqrt((y0 * y0 + y1 * y1) + y2 * y2), 1e-12)
    y0, y1, y2 = y0 / nrm, y1 / nrm, y2 / nrm
    x0 = y1 * z2 - y2 * z1
    x1 = y2 * z0 - y0 * z2
    x2 = y0 * z1 - y1 * z0
    dforce = sp[11]
    if duct and math.isfinite(dforce):
        a_duct = dforce / c[C_MASS]
    frac = _mn(_mx((c[C_PUSH] if a_duct >= 0.0 else c[C_PULL]) * a_duct, -1.0), 1.0)
    fr = _mn(_mx(frac, -1.0), 1.0)
    x[X_AD], x[X_AD + 1], x[X_AD + 2] = ad0, ad1, ad2
    x[X_AQ], x[X_AQ + 1], x[X_AQ + 2] = aq0, aq1, aq2
    x[X_ADUCT] = a_duct
    r = X_ROTR
    x[r], x[r + 1], x[r + 2] = x0, y0, z0
    x[r + 3], x[r + 4], x[r + 5] = x1, y1, z1
    x[r + 6], x[r + 7], x[r + 8] = x2, y2, z2
    x[X_FRAC] = frac
    x[X_UDUCT] = _sign(fr) * math.sqrt(abs(fr))


@njit(cache=True)
def _row(x, u, sp, duct, outer, renorm, c):  # type: ignore[no-untyped-def]
    """One step of one run (see the module docstring)."""
    dt = c[C_DT]
    rot = (x[X_R], x[X_R + 1], x[X_R + 2], x[X_R + 3], x[X_R + 4], x[X_R + 5], x[X_R + 6],
           x[X_R + 7], x[X_R + 8])
    err = (u[U_ERR], u[U_ERR + 1], u[U_ERR + 2], u[U_ERR + 3], u[U_ERR + 4], u[U_ERR + 5],
           u[U_ERR + 6], u[U_ERR + 7], u[U_ERR + 8])
    rh = _mm(rot, err)
    for j in range(9):
        x[X_RHAT + j] = rh[j]
    if outer:
        _outer(x, sp, duct, c)
    # Eq. 8: collective thrust with the estimated body z axis
    az0, az1, az2 = x[X_AQ] * rh[2], x[X_AQ + 1] * rh[5], x[X_AQ + 2] * rh[8]
    thrust = _mn(_mx(c[C_MASS] * ((az0 + az1) + az2), c[C_TLO]), c[C_THI])
    x[X_THRUST] = thrust
    rr = X_ROTR
    rot_r = (x[rr], x[rr + 1], x[rr + 2], x[rr + 3], x[rr + 4], x[rr + 5], x[rr + 6],
             x[rr + 7], x[rr + 8])
    m = _mtm(rot_r, rh)
    e0, e1, e2 = (m[7] - m[5]) * 0.5, (m[2] - m[6]) * 0.5, (m[3] - m[1]) * 0.5
    wd0 = c[C_NKR] * e0
    wd1 = c[C_NKR + 1] * e1
    wd2 = c[C_NKR + 2] * e2 + sp[10]
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for j in range(3):
        wd = wd0 if j == 0 else (wd1 if j == 1 else wd2)
        lim = c[C_RLIM + j]
        we = _mn(_mx(wd, -lim), lim) - x[X_GYRO + j]
        ilim = c[C_ILIM]
        ri = _mn(_mx(x[X_RINT + j] + we * dt, -ilim), ilim)
        x[X_RINT + j] = ri
        draw = (we - x[X_PERR + j]) / dt
        x[X_PERR + j] = we
        df = x[X_DFILT + j]
        df = df + (draw - df) * c[C_DALPHA]
        x[X_DFILT + j] = df
        tq = c[C_J + j] * ((c[C_RKP + j] * we + c[C_RKI + j] * ri) + c[C_RKD + j] * df)
        s = tq / c[C_SCALE + j]
        if j == 0:
            t0 = s
        elif j == 1:
            t1 = s
        else:
            t2 = s
    # quad mixer (inverse of Eq. 1/3), rotor output stage, duct command
    q0 = (((thrust - t0) - t1) - t2) * 0.25
    q1 = (((thrust + t0) - t1) + t2) * 0.25
    q2 = (((thrust + t0) + t1) - t2) * 0.25
    q3 = (((thrust - t0) + t1) + t2) * 0.25
    rk, idle, rmax = c[C_RK], c[C_IDLE], c[C_RMAX]
    for j in range(4):
        q = q0 if j == 0 else (q1 if j == 1 else (q2 if j == 2 else q3))
        x[X_CMD + j] = _mn(_mx(math.sqrt(_mx(q, 0.0) / rk), idle), rmax) / rmax
    x[X_CMD + 4] = x[X_UDUCT]
    x[X_CMD + 5] = x[X_UDUCT]
    # actuators: lag, dead band, thrust k rpm^2, noise gain
    th = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for j in range(6):
        cmd = x[X_CMD + j]
        target = cmd * (rmax if j < 4 else c[C_DMAX])
        if j >= 4 and abs(cmd) < c[C_DEAD]:
            target = 0.0
        r = x[X_RPM + j]
        r = r + (target - r) * c[C_ALPHA + j]
        x[X_RPM + j] = r
        t = rk * (r * r) if j < 4 else ((c[C_DPUSHK] if r >= 0.0 else c[C_DPULLK]) * r) * abs(r)
        th[j] = t * u[U_GAIN + j]
    # wrench (Eq. 1, 3, 4)
    fz = ((th[0] + th[1]) + th[2]) + th[3]
    sx = ((-th[0] + th[1]) + th[2]) + -th[3]
    sy = ((-th[0] + -th[1]) + th[2]) + th[3]
    sz = ((-th[0] + th[1]) + -th[2]) + th[3]
    fx = th[4] + th[5]
    tau0 = sx * c[C_SCALE] + u[U_GT]
    tau1 = (sy * c[C_SCALE + 1] + c[C_DH] * fx) + u[U_GT + 1]
    tau2 = sz * c[C_SCALE + 2] + u[U_GT + 2]
    # specific force, world: (R F_b + F_ext - c_d v) / m
    mass, cd = c[C_MASS], c[C_CD]
    sw0 = (((rot[0] * fx + rot[1] * 0.0) + rot[2] * fz) + u[U_GF] - cd * x[X_V]) / mass
    sw1 = (((rot[3] * fx + rot[4] * 0.0) + rot[5] * fz) + u[U_GF + 1] - cd * x[X_V + 1]) / mass
    sw2 = (((rot[6] * fx + rot[7] * 0.0) + rot[8] * fz) + u[U_GF + 2] - cd * x[X_V + 2]) / mass
    # rigid body (Eq. 5-6)
    v0 = x[X_V] + (sw0 - 0.0) * dt
    v1 = x[X_V + 1] + (sw1 - 0.0) * dt
    v2 = x[X_V + 2] + (sw2 - c[C_G]) * dt
    x[X_V], x[X_V + 1], x[X_V + 2] = v0, v1, v2
    x[X_P] = x[X_P] + v0 * dt
    x[X_P + 1] = x[X_P + 1] + v1 * dt
    x[X_P + 2] = x[X_P + 2] + v2 * dt
    w0, w1, w2 = x[X_W], x[X_W + 1], x[X_W + 2]
    wdot0 = (tau0 - (c[C_GYRO] * w1) * w2) / c[C_J]
    wdot1 = (tau1 - (c[C_GYRO + 1] * w2) * w0) / c[C_J + 1]
    wdot2 = (tau2 - (c[C_GYRO + 2] * w0) * w1) / c[C_J + 2]
    px = (w0 + (0.5 * wdot0) * dt) * dt
    py = (w1 + (0.5 * wdot1) * dt) * dt
    pz = (w2 + (0.5 * wdot2) * dt) * dt
    xx, yy, zz = px * px, py * py, pz * pz
    theta2 = (xx + yy) + zz
    if theta2 < 1e-8:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        theta = math.sqrt(theta2)
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / (theta * theta)
    bxy, bxz, byz = (b * px) * py, (b * px) * pz, (b * py) * pz
    ax, ay, az = a * px, a * py, a * pz
    ex = (1.0 - b * (yy + zz), bxy - az, bxz + ay,
          bxy + az, 1.0 - b * (xx + zz), byz - ax,
          bxz - ay, byz + ax, 1.0 - b * (xx + yy))
    rn = _mm(rot, ex)
    if renorm:
        m2 = _mm(_mmt(rn, rn), rn)
        for j in range(9):
            x[X_R + j] = 1.5 * rn[j] - 0.5 * m2[j]
    else:
        for j in range(9):
            x[X_R + j] = rn[j]
    w0 = w0 + wdot0 * dt
    w1 = w1 + wdot1 * dt
    w2 = w2 + wdot2 * dt
    x[X_W], x[X_W + 1], x[X_W + 2] = w0, w1, w2
    # IMU: specific force in the body frame (R^T f), plus the held noise; gyro
    r9 = X_R
    for j in range(3):
        fb = (x[r9 + j] * sw0 + x[r9 + 3 + j] * sw1) + x[r9 + 6 + j] * sw2
        x[X_FB + j] = fb
        x[X_ACC + j] = fb + u[U_ANOISE + j]
        wj = w0 if j == 0 else (w1 if j == 1 else w2)
        x[X_GYRO + j] = (wj + u[U_GBIAS + j]) + u[U_GNOISE + j]
    # estimator prediction with the estimated attitude
    a0, a1, a2 = x[X_ACC], x[X_ACC + 1], x[X_ACC + 2]
    for j in range(3):
        mv = (rh[3 * j] * a0 + rh[3 * j + 1] * a1) + rh[3 * j + 2] * a2
        ev = x[X_EV + j] + (mv - (c[C_G] if j == 2 else 0.0)) * dt
        x[X_EV + j] = ev
        x[X_EP + j] = x[X_EP + j] + ev * dt


@njit(cache=True)
def core_step(k, duct, outer, renorm, xs, us, ref, c):  # type: ignore[no-untyped-def]
    """One physics step of every run: ``xs`` (n, X_WIDTH) updated in place; ``us`` (n,
    U_WIDTH) the held inputs; ``ref`` (steps, 12) p3 v3 a3 yaw yaw_rate duct-force; ``c``
    the constants."""
    sp = ref[k]
    for i in range(len(xs)):
        _row(xs[i], us[i], sp, duct, outer, renorm, c)


@njit(cache=True)
def run_chunk(k0, k1, outer_decim, latency, assumed, duct, mocap, xs, useq, ref, c,  # type: ignore[no-untyped-def]
              est_ring, zq, hx):
    """Steps ``k0 .. k1 - 1`` of every run, with the Vicon delivery and capture of
    ``ductam_logs.sim.estimator.Estimator`` (constant latency: at most one residual per step)
    done here too. ``useq[k - k0]`` the held inputs of step k; ``duct``, ``mocap`` (steps,)
    flags; ``est_ring`` (size, n, 3) the estimator's past estimates (index = step % size);
    ``zq`` (latency + 2, n, 3) the captured, undelivered measurements; ``hx[k - k0]`` gets
    ``xs`` after step k."""
    n = xs.shape[0]
    size = est_ring.shape[0]
    nq = zq.shape[0]
    for k in range(k0, k1):
        j = k - k0
        sp = ref[k]
        # deliver: the capture of step cap = k - 1 - latency (if a Vicon frame) arrives now
        cap = k - 1 - latency
        if cap >= 0 and mocap[cap]:
            cmp = min(max(cap + 1 + latency - assumed, k - size + 1), k)
            for i in range(n):
                x = xs[i]
                for a in range(3):
                    r = zq[cap % nq, i, a] - est_ring[cmp % size, i, a]
                    x[X_EP + a] = x[X_EP + a] + c[C_EKP] * r
                    x[X_EV + a] = x[X_EV + a] + c[C_EKV] * r
        outer = k % outer_decim == 0
        renorm = k % 20 == 19
        for i in range(n):
            x = xs[i]
            u = useq[j, i]
            _row(x, u, sp, duct[k], outer, renorm, c)
            for a in range(3):
                est_ring[(k + 1) % size, i, a] = x[X_EP + a]
            if mocap[k]:
                for a in range(3):
                    z = x[X_P + a] + c[C_MSTD] * u[U_MXI + a]
                    x[X_Z + a] = z
                    zq[k % nq, i, a] = z
            hx[j, i, :] = x
