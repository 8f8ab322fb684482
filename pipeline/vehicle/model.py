"""The 6-DOF equations of motion of the Tethys LRAUV, term by term (§2.2 and Appendix B of the reference).

Conventions
-----------
SNAME body axes: x forward, y starboard, z down; origin at the centre of buoyancy. Earth axes north, east,
down (z is depth, positive down). Euler angles φ (roll), θ (pitch, positive nose up), ψ (heading).
Body velocities ν = [u, v, w, p, q, r] [m/s, rad/s]. Forces [N] and moments [N·m] are returned as
6-tuples (X, Y, Z, K, M, N), so that the compiled kernel builds no arrays.

Control signs: a positive elevator angle δe gives a nose-down (negative) pitch moment; a positive rudder
angle δr gives a negative yaw moment (as MBARI's fin model); thrust is positive forward.

The equation of motion is M ν̇ = τ (Eq. 2.7) with the generalised force assembled from named terms,
in the manner of Fossen (2011):

    τ = τ_hydrostatic + τ_rigid_body + τ_damping + τ_lift + τ_added_mass + τ_fins + τ_propulsion

Every function is compiled with numba (``cache=True``) and callable from Python; ``.py_func`` gives the
same equations as plain Python (the benchmark compares the two).

References
----------
.. [1] B. Y. Raanan, "Fault detection for long-duration AUV missions with minimal human intervention",
   MBARI internship report, 2014 (the reference; its MATLAB is public in braanan/lrauv.sim).
.. [2] T. Prestero, "Verification of a six-degree of freedom simulation model for the REMUS autonomous
   underwater vehicle", MSc thesis, MIT/WHOI, 2001.
.. [3] T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", Wiley, 2011.
"""
from __future__ import annotations

import math

import numpy as np

from pipeline.jit import kernel

from pipeline.vehicle.coefficients import VehicleCoefficients

STATE_NAMES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")
"""Order of the state vector, Eq. 2.9."""
STATE_UNITS: tuple[str, ...] = ("m/s",) * 3 + ("rad/s",) * 3 + ("m",) * 3 + ("rad",) * 3
STATE_INDEX: dict[str, int] = {name: i for i, name in enumerate(STATE_NAMES)}


@kernel
def center_of_gravity_x(vc: VehicleCoefficients, mass_position: float, cg_x_offset: float) -> float:
    """x of the centre of gravity [m] with the battery at ``mass_position`` [m].

    x_G = (m_batt · mass_position + m_drop · x_drop) / m + x_G,fixed + Δx_G, as the reference's
    driver (App. B). ``cg_x_offset`` [m] is the calibrated Δx_G (positive forward).
    """
    return ((vc.movable_mass * mass_position + vc.drop_weight_mass * vc.drop_weight_x) / vc.mass
            + vc.x_g_fixed + cg_x_offset)


@kernel
def weight_and_buoyancy(vc: VehicleCoefficients, buoyancy_offset: float,
                        buoyancy_volume: float, depth: float) -> tuple[float, float]:
    """Weight W and buoyancy B [N] at ``depth`` [m, positive down].

    W = m g; B = ρ g (V + ΔV_engine + V_z · z) + g · buoyancy_offset. ``buoyancy_offset`` [kg] is (B − W)/g
    beyond the configured volume (positive = vehicle light); ``buoyancy_volume`` [m³] is the buoyancy
    engine's displacement relative to its neutral setting; V_z (``volume_per_depth``, 0 in App. A) is the
    hull's compressibility or, as an apparent value, the stratification. The reference fixes W = B; here
    they are separate so that a light or heavy vehicle is a parameter.
    """
    weight = vc.mass * vc.g
    buoyancy = (vc.rho * vc.g * (vc.volume + buoyancy_volume + vc.volume_per_depth * depth)
                + vc.g * buoyancy_offset)
    return weight, buoyancy


@kernel
def engine_buoyancy(vc: VehicleCoefficients, engine_volume: float) -> float:
    """The buoyancy engine's share of the buoyancy [N]: ρ g ΔV for ``engine_volume`` ΔV [m³] beyond its median
    setting, which acts at ``buoyancy_engine_x`` (`hydrostatic_forces`)."""
    return vc.rho * vc.g * engine_volume


@kernel
def mass_matrix_into(vc: VehicleCoefficients, x_g: float, out: np.ndarray) -> None:
    """Fill ``out`` (6×6) with the rigid-body plus added mass matrix of Eq. 2.7 [kg, kg·m, kg·m²]."""
    m = vc.mass
    mxg, myg, mzg = m * x_g, m * vc.y_g, m * vc.z_g
    out[:, :] = 0.0
    out[0, 0] = m - vc.Xudot
    out[0, 4] = mzg
    out[0, 5] = -myg
    out[1, 1] = m - vc.Yvdot
    out[1, 3] = -mzg
    out[1, 5] = mxg - vc.Yrdot
    out[2, 2] = m - vc.Zwdot
    out[2, 3] = myg
    out[2, 4] = -mxg - vc.Zqdot
    out[3, 1] = -mzg
    out[3, 2] = myg
    out[3, 3] = vc.Ixx - vc.Kpdot
    out[4, 0] = mzg
    out[4, 2] = -mxg - vc.Mwdot
    out[4, 4] = vc.Iyy - vc.Mqdot
    out[5, 0] = -myg
    out[5, 1] = mxg - vc.Nvdot
    out[5, 5] = vc.Izz - vc.Nrdot


@kernel
def invert_spd_into(a: np.ndarray, work: np.ndarray, out: np.ndarray) -> None:
    """Invert a symmetric positive definite matrix by Gauss–Jordan elimination without pivoting.

    ``a`` is left untouched; ``work`` is scratch of the same shape. No allocation, so the kernel can call
    it whenever x_G changes.
    """
    n = a.shape[0]
    work[:, :] = a
    out[:, :] = 0.0
    for i in range(n):
        out[i, i] = 1.0
    for col in range(n):
        inv_pivot = 1.0 / work[col, col]
        for j in range(n):
            work[col, j] *= inv_pivot
            out[col, j] *= inv_pivot
        for row in range(n):
            if row != col:
                factor = work[row, col]
                if factor != 0.0:
                    for j in range(n):
                        work[row, j] -= factor * work[col, j]
                        out[row, j] -= factor * out[col, j]


@kernel
def inverse_mass_matrix_into(vc: VehicleCoefficients, x_g: float, matrix: np.ndarray, work: np.ndarray,
                             out: np.ndarray) -> None:
    """M⁻¹ at ``x_g`` [m] into ``out``; ``matrix`` and ``work`` are 6×6 scratch (no allocation).

    The integrators call it only when the battery has moved x_G, as M depends on nothing else.
    """
    mass_matrix_into(vc, x_g, matrix)
    invert_spd_into(matrix, work, out)


def mass_matrix(vc: VehicleCoefficients, x_g: float) -> np.ndarray:
    """The mass matrix of Eq. 2.7 as a new 6×6 array (see `mass_matrix_into`)."""
    out = np.empty((6, 6))
    mass_matrix_into(vc, x_g, out)
    return out


@kernel
def hydrostatic_forces(weight: float, buoyancy: float, engine_buoyancy: float, x_g: float, y_g: float, z_g: float,
                       x_b: float, y_b: float, z_b: float, x_engine: float, sphi: float, cphi: float, sth: float,
                       cth: float) -> tuple[float, float, float, float, float, float]:
    """Restoring forces and moments of weight and buoyancy (X_HS … N_HS of Eqs. 2.1–2.6).

    Weight acts at r_G, buoyancy at r_B (Fossen 2011, Eq. 4.6), except ``engine_buoyancy`` [N], the buoyancy
    engine's share of ``buoyancy``, which acts at (x_engine, y_b, z_b): Eq. 2.3 has one centre of buoyancy, but
    the engine sits where it sits, and a log that moves it pitches the vehicle by ρ g ΔV x_engine. The Y and Z
    terms use the roll angle φ (the reference's code uses ψ there, harmless only while W = B). The attitude
    enters as the sines and cosines of φ and θ, which the caller shares with the kinematics.
    """
    net = weight - buoyancy
    wx = x_g * weight - x_b * buoyancy - (x_engine - x_b) * engine_buoyancy
    wy, wz = y_g * weight - y_b * buoyancy, z_g * weight - z_b * buoyancy
    return (-net * sth,
            net * cth * sphi,
            net * cth * cphi,
            wy * cth * cphi - wz * cth * sphi,
            -wz * sth - wx * cth * cphi,
            wx * cth * sphi + wy * sth)


@kernel
def rigid_body_forces(vc: VehicleCoefficients, x_g: float, u: float, v: float, w: float, p: float,
                      q: float, r: float) -> tuple[float, float, float, float, float, float]:
    """Centripetal and Coriolis terms of the rigid body with its centre of gravity at r_G.

    The velocity-dependent rigid-body terms of Eqs. 2.1–2.6 (the m·… products), written for a general
    r_G as the Newton–Euler equations (Prestero 2001, Eq. 3.11; Fossen 2011, Eq. 3.64). With the
    reference's slip corrected: the roll inertia term is (Izz − Iyy)·q·r.
    """
    m = vc.mass
    y_g, z_g = vc.y_g, vc.z_g
    return (m * (v * r - w * q + x_g * (q * q + r * r) - y_g * p * q - z_g * p * r),
            m * (w * p - u * r + y_g * (r * r + p * p) - z_g * q * r - x_g * q * p),
            m * (u * q - v * p + z_g * (p * p + q * q) - x_g * r * p - y_g * r * q),
            -(vc.Izz - vc.Iyy) * q * r + m * y_g * (u * q - v * p) - m * z_g * (w * p - u * r),
            -(vc.Ixx - vc.Izz) * r * p - m * z_g * (w * q - v * r) - m * x_g * (u * q - v * p),
            -(vc.Iyy - vc.Ixx) * p * q - m * x_g * (u * r - w * p) + m * y_g * (w * q - v * r))


@kernel
def damping_forces(vc: VehicleCoefficients, pitch_damping_scale: float, u: float, v: float, w: float,
                   p: float, q: float, r: float) -> tuple[float, float, float, float, float, float]:
    """Axial and cross-flow quadratic drag (X_u|u|, Y_v|v|, …, M_q|q| of Eqs. 2.1–2.6).

    ``pitch_damping_scale`` [-] multiplies M_q|q| (the calibrated ratio actual/modelled M_qq).
    """
    return (vc.Xuu * u * abs(u) + vc.Xvv * v * v + vc.Xww * w * w,
            vc.Yvv * v * abs(v) + vc.Yrr * r * abs(r),
            vc.Zww * w * abs(w) + vc.Zqq * q * abs(q),
            vc.Kpp * p * abs(p),
            vc.Mww * w * abs(w) + pitch_damping_scale * vc.Mqq * q * abs(q),
            vc.Nvv * v * abs(v) + vc.Nrr * r * abs(r))


@kernel
def body_lift_forces(vc: VehicleCoefficients, u: float, v: float,
                     w: float) -> tuple[float, float, float, float, float, float]:
    """Hull lift and Munk moment (Y_uv, Z_uw, M_uw, N_uv of Eqs. 2.2, 2.3, 2.5, 2.6)."""
    return (0.0, vc.Yuv * u * v, vc.Zuw * u * w, 0.0, vc.Muw * u * w, vc.Nuv * u * v)


@kernel
def added_mass_cross_forces(vc: VehicleCoefficients, u: float, v: float, w: float, p: float, q: float,
                            r: float) -> tuple[float, float, float, float, float, float]:
    """Added-mass Coriolis and centripetal cross terms (X_wq, Y_ur, Z_uq, M_uq, N_ur, … of Eqs. 2.1–2.6)."""
    return (vc.Xwq * w * q + vc.Xqq * q * q + vc.Xvr * v * r + vc.Xrr * r * r,
            vc.Yur * u * r + vc.Ywp * w * p + vc.Ypq * p * q,
            vc.Zuq * u * q + vc.Zvp * v * p + vc.Zrp * r * p,
            0.0,
            vc.Muq * u * q + vc.Mvp * v * p + vc.Mrp * r * p,
            vc.Nur * u * r + vc.Nwp * w * p + vc.Npq * p * q)


@kernel
def fin_force(vc: VehicleCoefficients, y_f: float, z_f: float, delta: float, is_rudder: bool,
              lift_slope_scale: float, u: float, v: float, w: float, p: float, q: float,
              r: float) -> tuple[float, float, float, float, float, float]:
    """Force and moment of one fin at (x_fin, y_f, z_f) [m] deflected by ``delta`` [rad].

    MBARI's fin model as the reference used it: the local flow at the fin includes the body rates
    (v_fin = ν_lin + ω × r_fin); the flow angle is γ = w_fin/u_fin for an elevator and −v_fin/u_fin for a
    rudder, and the angle of attack α = δ + γ; C_L = dCL·α + (CDC/ARE)·α|α| below the stall angle α_s, and
    beyond it the fraction ``fin_lift_kept_past_stall`` of C_L(α_s) plus
    ``fin_lift_slope_past_stall``·(|α| − α_s), never changing sign (both 0 in robsFins.m: no lift beyond; a
    LiftDrag fin keeps its stall lift and loses it at its own slope); C_D = Cd0 + C_L²/(π·ARE·e). The model
    resolves lift L and drag D by α into the fin frame and by δ into body axes; the two rotations compose to
    one by γ, which is what is computed here (elevator: X = L sin γ − D cos γ, Z = −L cos γ − D sin γ).
    ``lift_slope_scale`` [-] multiplies dCL. No force when the axial flow at the fin is below the cut-off speed
    (the model assumes forward flow).
    """
    x_f = vc.fin_x
    uf = u + q * z_f - r * y_f
    vf = v + r * x_f - p * z_f
    wf = w + p * y_f - q * x_f
    if uf < vc.fin_speed_cutoff:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    flow_angle = -vf / uf if is_rudder else wf / uf
    alpha = delta + flow_angle
    stall = vc.fin_stall_angle
    attached = min(abs(alpha), stall)  # the attached-flow law up to the stall, and its lift there beyond
    lift_magnitude = (lift_slope_scale * vc.fin_lift_slope * attached
                      + vc.fin_crossflow_drag / vc.fin_aspect_ratio * attached * attached)
    if abs(alpha) >= stall:
        lift_magnitude = max(0.0, vc.fin_lift_kept_past_stall * lift_magnitude
                             + vc.fin_lift_slope_past_stall * (abs(alpha) - stall))
    lift_coef = math.copysign(lift_magnitude, alpha)
    drag_coef = vc.fin_min_drag + lift_coef * lift_coef / (math.pi * vc.fin_aspect_ratio * vc.fin_oswald_efficiency)
    dynamic_force = 0.5 * vc.rho * vc.fin_area * (uf * uf + vf * vf + wf * wf)
    lift, drag = dynamic_force * lift_coef, dynamic_force * drag_coef
    sg = math.sin(flow_angle)
    # cos from sin saves a libm call in the hot loop; exact while |γ| < 90°, i.e. while u_fin > |w_fin|/1.57
    cg = math.sqrt(1.0 - sg * sg) if abs(flow_angle) < 0.5 * math.pi else math.cos(flow_angle)
    fx = lift * sg - drag * cg
    if is_rudder:
        fy, fz = lift * cg + drag * sg, 0.0
    else:
        fy, fz = 0.0, -lift * cg - drag * sg
    return fx, fy, fz, y_f * fz - z_f * fy, z_f * fx - x_f * fz, x_f * fy - y_f * fx


@kernel
def fin_forces(vc: VehicleCoefficients, delta_e: float, delta_r: float, lift_slope_scale: float, u: float,
               v: float, w: float, p: float, q: float,
               r: float) -> tuple[float, float, float, float, float, float]:
    """Sum over the four fins (ΣX_fins … ΣN_fins of Eqs. 2.1–2.6): port and starboard elevators at
    y = ∓fin_offset, upper and lower rudders at z = ∓fin_offset, all at x = fin_x."""
    d = vc.fin_offset
    a = fin_force(vc, -d, 0.0, delta_e, False, lift_slope_scale, u, v, w, p, q, r)
    b = fin_force(vc, d, 0.0, delta_e, False, lift_slope_scale, u, v, w, p, q, r)
    c = fin_force(vc, 0.0, -d, delta_r, True, lift_slope_scale, u, v, w, p, q, r)
    e = fin_force(vc, 0.0, d, delta_r, True, lift_slope_scale, u, v, w, p, q, r)
    return (a[0] + b[0] + c[0] + e[0], a[1] + b[1] + c[1] + e[1], a[2] + b[2] + c[2] + e[2],
            a[3] + b[3] + c[3] + e[3], a[4] + b[4] + c[4] + e[4], a[5] + b[5] + c[5] + e[5])


@kernel
def kinematics(s1: float, c1: float, s2: float, c2: float, s3: float, c3: float, u: float, v: float,
               w: float, p: float, q: float, r: float) -> tuple[float, float, float, float, float, float]:
    """Earth-frame rates [ẋ, ẏ, ż, φ̇, θ̇, ψ̇] from body velocities (zyx Euler angles; the last six rows
    of the reference's state derivative). ``s1, c1, s2, c2, s3, c3`` are the sines and cosines of φ, θ, ψ.
    Singular at θ = ±90°."""
    t2 = s2 / c2
    return (c3 * c2 * u + (c3 * s2 * s1 - s3 * c1) * v + (s3 * s1 + c3 * c1 * s2) * w,
            s3 * c2 * u + (c1 * c3 + s1 * s2 * s3) * v + (c1 * s2 * s3 - c3 * s1) * w,
            -s2 * u + c2 * s1 * v + c1 * c2 * w,
            p + s1 * t2 * q + c1 * t2 * r,
            c1 * q - s1 * r,
            s1 / c2 * q + c1 / c2 * r)


@kernel
def generalized_forces(vc: VehicleCoefficients, x: np.ndarray, delta_e: float, delta_r: float,
                       thrust: float, torque: float, x_g: float, weight: float, buoyancy: float,
                       engine_buoyancy: float, pitch_damping_scale: float,
                       lift_slope_scale: float) -> tuple[float, float, float, float, float, float]:
    """ΣX … ΣN, the right-hand sides of Eqs. 2.1–2.6, for state ``x`` (Eq. 2.9) and the given inputs.

    ``thrust`` [N] acts along x and ``torque`` [N·m] about x (X_prop, K_prop of Eq. 2.10); ``engine_buoyancy``
    [N] is the buoyancy engine's share of ``buoyancy`` (`engine_buoyancy`).
    """
    return generalized_forces_at(vc, x, delta_e, delta_r, thrust, torque, x_g, weight, buoyancy, engine_buoyancy,
                                 pitch_damping_scale, lift_slope_scale, math.sin(x[9]), math.cos(x[9]),
                                 math.sin(x[10]), math.cos(x[10]))


@kernel
def generalized_forces_at(vc: VehicleCoefficients, x: np.ndarray, delta_e: float, delta_r: float, thrust: float,
                          torque: float, x_g: float, weight: float, buoyancy: float, engine_buoyancy: float,
                          pitch_damping_scale: float, lift_slope_scale: float, sphi: float, cphi: float, sth: float,
                          cth: float) -> tuple[float, float, float, float, float, float]:
    """`generalized_forces` with the sines and cosines of φ and θ given: the state derivative shares them with
    the kinematics (the hot loop's trigonometry is about a third of its time; the same values, 7 % faster)."""
    u, v, w, p, q, r = x[0], x[1], x[2], x[3], x[4], x[5]
    hs = hydrostatic_forces(weight, buoyancy, engine_buoyancy, x_g, vc.y_g, vc.z_g, vc.x_b, vc.y_b, vc.z_b,
                            vc.buoyancy_engine_x, sphi, cphi, sth, cth)
    rb = rigid_body_forces(vc, x_g, u, v, w, p, q, r)
    dp = damping_forces(vc, pitch_damping_scale, u, v, w, p, q, r)
    bl = body_lift_forces(vc, u, v, w)
    am = added_mass_cross_forces(vc, u, v, w, p, q, r)
    fn = fin_forces(vc, delta_e, delta_r, lift_slope_scale, u, v, w, p, q, r)
    return (hs[0] + rb[0] + dp[0] + bl[0] + am[0] + fn[0] + thrust,
            hs[1] + rb[1] + dp[1] + bl[1] + am[1] + fn[1],
            hs[2] + rb[2] + dp[2] + bl[2] + am[2] + fn[2],
            hs[3] + rb[3] + dp[3] + bl[3] + am[3] + fn[3] + torque,
            hs[4] + rb[4] + dp[4] + bl[4] + am[4] + fn[4],
            hs[5] + rb[5] + dp[5] + bl[5] + am[5] + fn[5])


@kernel
def state_derivative_into(vc: VehicleCoefficients, x: np.ndarray, delta_e: float, delta_r: float,
                          thrust: float, torque: float, x_g: float, weight: float, buoyancy: float,
                          engine_buoyancy: float, pitch_damping_scale: float, lift_slope_scale: float,
                          inverse_mass: np.ndarray, out: np.ndarray) -> None:
    """ẋ = f(x, u) (Eq. 2.8): body accelerations M⁻¹τ (Eq. 2.7) and Earth-frame rates, into ``out``.

    ``inverse_mass`` must be the inverse of `mass_matrix_into` at the same ``x_g``.
    """
    sphi, cphi, sth, cth = math.sin(x[9]), math.cos(x[9]), math.sin(x[10]), math.cos(x[10])
    tau = generalized_forces_at(vc, x, delta_e, delta_r, thrust, torque, x_g, weight, buoyancy, engine_buoyancy,
                                pitch_damping_scale, lift_slope_scale, sphi, cphi, sth, cth)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += inverse_mass[i, j] * tau[j]
        out[i] = acc
    eta_dot = kinematics(sphi, cphi, sth, cth, math.sin(x[11]), math.cos(x[11]), x[0], x[1], x[2], x[3], x[4], x[5])
    for i in range(6):
        out[6 + i] = eta_dot[i]


@kernel
def axial_drag_thrust(vc: VehicleCoefficients, speed: np.ndarray | float) -> np.ndarray | float:
    """Thrust [N] equal to the hull's axial drag at ``speed`` [m/s]: −X_u|u| · u|u|.

    The reference's propulsion model (LRAUV_Xprop.m): no thrust is logged, so the propeller is taken to
    balance the drag at the logged speed.
    """
    return -vc.Xuu * speed * np.abs(speed)
