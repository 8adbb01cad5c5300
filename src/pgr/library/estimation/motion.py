"""Motion models of the EKF-SLAM prediction step, with their Jacobians.

Symbols (dissertation -> code):

==============  =================  ==============================================================
symbol          name               meaning
==============  =================  ==============================================================
x, y            ``pose[0:2]``      position of the sensor (laser) in the map frame (m)
phi             ``pose[2]``        heading of the vehicle (rad)
v               ``v``              speed of the rear-axle midpoint (m/s)
alpha           ``steer``          front-wheel steering angle (rad)
omega           ``omega``          turn rate (rad/s): ``v tan(alpha) / L`` for the car
L               ``wheelbase``      rear axle - front axle (m)
a               ``a``              sensor ahead of the rear axle, along the body axis (m)
b               ``b``              sensor to the left of the body axis (m) (Victoria Park: 0.5)
H               ``encoder_offset`` lateral offset of the speed encoder on the rear-left wheel (m)
dt              ``dt``             length of the step (s)
G_t             ``G``              d pose' / d pose (6-15)
V_t             ``V``              d pose' / d (control): maps the control noise into the pose
==============  =================  ==============================================================

(6-10) moves the sensor point, which sits ``a`` ahead of the rear axle: the rear-axle midpoint
moves at ``v`` along the heading and the body turns at ``omega``, so the sensor point moves at
``v (cos phi, sin phi) + omega (-(a sin phi + b cos phi), a cos phi - b sin phi)``. With ``b = 0``
this is (6-10) term by term, and its pose Jacobian is (6-15). The step is the paper's first-order
(Euler) step; the models return ``(pose', G, V)`` and never touch a covariance.

The Victoria Park vehicle measures its speed ``v_e`` on the rear-left wheel, ``H`` to the left of
the centreline, so the centre speed is ``v = v_e / (1 - tan(alpha) H / L)`` (the dataset authors'
model, Guivant and Nebot 2001).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.models import Car
from pgr.library.params import declared, param, param_of, validate_fields

__all__ = [
    "StepModel",
    "offset_point_motion",
    "car_motion",
    "unicycle_motion",
    "victoria_park_motion",
    "offset_point_step",
    "car_step",
    "unicycle_step",
    "victoria_park_step",
    "as_arrays",
    "VICTORIA_PARK_VEHICLE",
]

# Each model is written once, in floats (``*_step``: ``(pose', G, V)`` as tuples, for the filter loops
# over the datasets, where a NumPy array per step costs more than the arithmetic); ``*_motion`` returns
# the same numbers as arrays.


def _arrays(out):
    new, G, V = out
    return np.array(new), np.array(G), np.array(V)


def as_arrays(motion):
    """``motion`` (a :class:`StepModel`, a ``*_step`` or a ``*_motion`` function) as a function that returns
    ``(pose', G, V)`` as new NumPy arrays, with the same numbers: for the code that does matrix algebra on them
    (the smoother's preintegration)."""

    def arrays(pose, u0: float, u1: float, dt: float):
        return _arrays(motion(pose, u0, u1, dt))

    return arrays


#: The Victoria Park vehicle (the dataset's ``info.txt``): wheelbase L = 2.83 m; the laser a = 0.95 m ahead of
#: the front axle (a = 0.95 + L from the rear axle) and b = 0.5 m to the left; the speed encoder on the rear-left
#: wheel, H = 0.76 m left of the centreline. The defaults of :func:`victoria_park_step`.
VICTORIA_PARK_VEHICLE = MappingProxyType({"wheelbase": 2.83, "a": 0.95 + 2.83, "b": 0.5, "encoder_offset": 0.76})


def offset_point_step(pose, v: float, omega: float, dt: float, a: float = 0.0, b: float = 0.0, midpoint: bool = False):
    """:func:`offset_point_motion` in floats: ``(pose', G, V)`` as tuples (rows)."""
    x, y, phi = float(pose[0]), float(pose[1]), float(pose[2])
    pm = phi + 0.5 * omega * dt if midpoint else phi
    c, s = math.cos(pm), math.sin(pm)
    ox = a * s + b * c  # the point's offset, rotated, as it enters the velocity
    oy = a * c - b * s
    new = (x + dt * (v * c - omega * ox), y + dt * (v * s + omega * oy), phi + dt * omega)
    dxdp = dt * (-v * s - omega * oy)  # d x' / d pm
    dydp = dt * (v * c - omega * ox)
    G = ((1.0, 0.0, dxdp), (0.0, 1.0, dydp), (0.0, 0.0, 1.0))
    v01, v11 = -dt * ox, dt * oy
    if midpoint:
        v01 += 0.5 * dt * dxdp
        v11 += 0.5 * dt * dydp
    V = ((dt * c, v01), (dt * s, v11), (0.0, dt))
    return new, G, V


def offset_point_motion(
    pose, v: float, omega: float, dt: float, a: float = 0.0, b: float = 0.0, midpoint: bool = False
):
    """One step of a point ``(a, b)`` in the body frame of a body moving at ``(v, omega)``.

    ``midpoint=False`` is the paper's Euler step (6-10); ``midpoint=True`` evaluates the heading at
    ``phi + omega dt / 2``, second-order accurate (exact for the rear axle on a circular arc up to
    O(dt^3)): a car at full lock sampled at 20 Hz turns 0.03 rad a step, and the Euler step then
    drifts sideways by about 0.25 mm a step, a bias the filter would have to absorb.
    Returns ``(pose', G, V)`` with ``V`` the Jacobian with respect to ``(v, omega)``.
    """
    return _arrays(offset_point_step(pose, v, omega, dt, a, b, midpoint))


def car_step(
    pose, v: float, steer: float, dt: float, wheelbase: float, a: float = 0.0, b: float = 0.0, midpoint: bool = False
):
    """:func:`car_motion` in floats."""
    t = math.tan(steer)
    omega = v * t / wheelbase
    new, G, Vw = offset_point_step(pose, v, omega, dt, a, b, midpoint)
    # chain rule: d omega / d v = tan / L, d omega / d steer = v (1 + tan^2) / L
    dw_dv = t / wheelbase
    dw_ds = v * (1.0 + t * t) / wheelbase
    (v00, v01), (v10, v11), (v20, v21) = Vw
    V = ((v00 + v01 * dw_dv, v01 * dw_ds), (v10 + v11 * dw_dv, v11 * dw_ds), (v20 + v21 * dw_dv, v21 * dw_ds))
    return new, G, V


def car_motion(
    pose, v: float, steer: float, dt: float, wheelbase: float, a: float = 0.0, b: float = 0.0, midpoint: bool = False
):
    """(6-10): the car-like model moving the sensor point ``a`` ahead (and ``b`` left) of the rear axle.

    Returns ``(pose', G, V)``; ``G`` is (6-15) (for ``b = 0``) and ``V`` the Jacobian with respect to
    ``(v, steer)``.
    """
    return _arrays(car_step(pose, v, steer, dt, wheelbase, a, b, midpoint))


def victoria_park_step(
    pose,
    encoder_speed: float,
    steer: float,
    dt: float,
    wheelbase: float = VICTORIA_PARK_VEHICLE["wheelbase"],
    a: float = VICTORIA_PARK_VEHICLE["a"],
    b: float = VICTORIA_PARK_VEHICLE["b"],
    encoder_offset: float = VICTORIA_PARK_VEHICLE["encoder_offset"],
):
    """:func:`victoria_park_motion` in floats."""
    t = math.tan(steer)
    den = 1.0 - t * encoder_offset / wheelbase
    v = encoder_speed / den
    new, G, Vc = car_step(pose, v, steer, dt, wheelbase, a, b)
    dv_de = 1.0 / den
    dv_ds = encoder_speed * encoder_offset * (1.0 + t * t) / (wheelbase * den * den)
    (v00, v01), (v10, v11), (v20, v21) = Vc
    V = ((v00 * dv_de, v01 + v00 * dv_ds), (v10 * dv_de, v11 + v10 * dv_ds), (v20 * dv_de, v21 + v20 * dv_ds))
    return new, G, V


def victoria_park_motion(
    pose,
    encoder_speed: float,
    steer: float,
    dt: float,
    wheelbase: float = VICTORIA_PARK_VEHICLE["wheelbase"],
    a: float = VICTORIA_PARK_VEHICLE["a"],
    b: float = VICTORIA_PARK_VEHICLE["b"],
    encoder_offset: float = VICTORIA_PARK_VEHICLE["encoder_offset"],
):
    """The Victoria Park vehicle: (6-10) with the laser offsets ``a``, ``b`` and the encoder offset ``H``.

    ``a`` is measured from the rear axle (info.txt gives 0.95 m ahead of the front axle, so
    ``a = 0.95 + L = 3.78`` m; the defaults are :data:`VICTORIA_PARK_VEHICLE`). Returns ``(pose', G, V)``
    with ``V`` with respect to ``(encoder_speed, steer)``.
    """
    return _arrays(victoria_park_step(pose, encoder_speed, steer, dt, wheelbase, a, b, encoder_offset))


def unicycle_step(pose, v: float, omega: float, dt: float, a: float = 0.0, b: float = 0.0, midpoint: bool = False):
    """:func:`unicycle_motion` in floats."""
    return offset_point_step(pose, v, omega, dt, a, b, midpoint)


def unicycle_motion(pose, v: float, omega: float, dt: float, a: float = 0.0, b: float = 0.0, midpoint: bool = False):
    """The two-wheeled (unicycle) model driven by ``(v, omega)``, moving a sensor at ``(a, b)``."""
    return offset_point_motion(pose, v, omega, dt, a, b, midpoint)


#: the models a :class:`StepModel` names, by their number in ``ekf.c`` (``pgr_model_step``)
STEP_KINDS = {"unicycle": 0, "car": 1, "victoria_park": 2}


#: the car's wheelbase, as :class:`pgr.library.models.Car` declares it (1 mm to 1 km)
_WHEELBASE = declared(Car)["wheelbase"][1]
#: a sensor's or an encoder's offset from the rear axle's midpoint (m)
_OFFSET = {"units": "m", "lo": -1e3, "lo_inclusive": True, "hi": 1e3}


@dataclass(frozen=True)
class StepModel:
    """One of the ``*_step`` models with its settings, as the filter loops call it: ``step(pose, u0, u1, dt)
    -> (pose', G, V)``. ``kind``: ``"unicycle"`` (u = (v, omega); ``a``, ``b``, ``midpoint``), ``"car"`` (u
    = (v, steer); ``wheelbase``, ``a``, ``b``, ``midpoint``) or ``"victoria_park"`` (u = (encoder speed,
    steer); ``wheelbase``, ``a``, ``b``, ``encoder_offset``, Euler only). A filter loop that knows the
    model by its kind runs the odometry between two scans in the filter's C kernel
    (:class:`pgr.library.estimation.kernel.OdometryRuns`), with the same bits."""

    kind: str = param("kind", "the motion model", kind="string", choices=tuple(STEP_KINDS))
    wheelbase: float = param_of(_WHEELBASE, default=1.0, doc="L, rear axle to front axle (car, Victoria Park)")
    a: float = param("a", "sensor ahead of the rear axle, along the body axis", default=0.0, **_OFFSET)
    b: float = param("b", "sensor to the left of the body axis", default=0.0, **_OFFSET)
    encoder_offset: float = param("encoder_offset", "H, speed encoder left of the centreline", default=0.0, **_OFFSET)
    midpoint: bool = param("midpoint", "the heading at the step's middle (else Euler)", kind="bool", default=False)

    def __post_init__(self) -> None:
        validate_fields(self)  # numbers become floats: the arithmetic of the *_step functions
        if self.kind == "victoria_park" and self.midpoint:
            raise ParameterError("midpoint", self.midpoint, "false for the Victoria Park model (its Euler step)")

    def __call__(self, pose, u0: float, u1: float, dt: float):
        if self.kind == "victoria_park":
            return victoria_park_step(pose, u0, u1, dt, self.wheelbase, self.a, self.b, self.encoder_offset)
        if self.kind == "car":
            return car_step(pose, u0, u1, dt, self.wheelbase, self.a, self.b, self.midpoint)
        return offset_point_step(pose, u0, u1, dt, self.a, self.b, self.midpoint)

    def settings(self) -> tuple[int, tuple[float, float, float, float, float]]:
        """The model's number and settings as ``ekf.c`` takes them (wheelbase, a, b, encoder offset, midpoint)."""
        return STEP_KINDS[self.kind], (
            float(self.wheelbase),
            float(self.a),
            float(self.b),
            float(self.encoder_offset),
            1.0 if self.midpoint else 0.0,
        )
