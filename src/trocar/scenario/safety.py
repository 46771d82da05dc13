"""The ``[safety]`` and ``[rcm_loop]`` tables of a scenario (SI units, validated).

:class:`SafetySpec` holds the limits of the safety monitor (:mod:`trocar.task.safety`), which
watches every tick of a physics run and, on a trip, aborts the task and retracts the instrument.
The defaults are the limits a surgical robot keeps (1 mm of RCM error, 2 N on the abdominal wall,
4x the wall force of a 1 mm error at the default stiffness) and lie orders of magnitude above the
largest values the shipped scenarios reach without faults (measured, seed 0: RCM error at most
5 um in the port, wall force 2.6 mN, no rim contact, no saturated tick, every joint at least
5.7 deg from its limit, the tip within 12 um of its plan; the README has the table), so that no
shipped scenario trips.

:class:`RcmLoopSpec` holds the RCM loop's choice of trocar point: the registered one, or a
tracked estimate (``estimate_fulcrum = true``) for a patient that moves.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Literal

from trocar.control.tool_estimate import CREEP, NOISE_FLOOR
from trocar.scenario import fields as f

#: Ways of estimating the trocar point online.
FULCRUM_METHODS = ("wall_force", "lines")
#: What the RCM loop measures its error of (``rcm_loop.error_source``).
ERROR_SOURCES = ("tracker", "kinematics", "adaptive")
#: Filters of the RCM loop's tool-in-hand estimate (``rcm_loop.tool_filter``).
TOOL_FILTERS = ("alpha_beta", "first_order")


@dataclass(frozen=True)
class SafetySpec:
    """Limits of the safety monitor.

    In the port (the tip past the wall plane in an RCM phase):

    Attributes:
        enabled: Whether the monitor runs (default true).
        rcm_max: Largest RCM error, shaft line to the true trocar point [m], in (0, 0.05].
        wall_force_max: Largest abdominal-wall force on the shaft [N], > 0.
        rim_force_max: Largest contact force of the instrument on the port rim [N], > 0.
        saturation_max_s: Longest run of ticks with saturated joint torques [s], > 0 (anywhere).
        tracker_lost_max_s: Longest instrument-tracker outage [s], > 0 (anywhere).
        joint_margin_deg: Smallest distance of every joint from its limit [deg], in [0, 10]
            (anywhere).
        path_max_m: Largest distance of the tip from its planned point where a tip path is
            planned (the path's allowed region, a tube about the plan) [m], > 0.
        port_depth_m: How deep past the wall plane the tip must be for the in-port checks [m],
            in [0, 0.05]: the first centimetre is the entry into the cannula, where the RCM loop
            finds a trocar point that has moved (breathing) and pulls the shaft onto it.
        retract_speed: Speed of the tip along the shaft while it is retracted after a trip
            [m/s], in (0, 0.1].
        go_home: Whether the arm then carries the instrument home if the free-space planner
            finds a path (default true; false: it stops where the retraction ends).

    A NaN in any sensed state or command always trips the monitor.
    """

    enabled: bool = True
    rcm_max: float = 1e-3
    wall_force_max: float = 2.0
    rim_force_max: float = 20.0
    saturation_max_s: float = 0.1
    tracker_lost_max_s: float = 0.1
    joint_margin_deg: float = 0.5
    path_max_m: float = 0.01
    port_depth_m: float = 0.01
    retract_speed: float = 0.02
    go_home: bool = True

    def __post_init__(self) -> None:
        """Validate every limit (the message names ``safety.<key>``)."""
        f.assign(self, "enabled", f.boolean(self.enabled, "safety.enabled"))
        f.assign(self, "go_home", f.boolean(self.go_home, "safety.go_home"))
        units = {
            "rcm_max": "m",
            "wall_force_max": "N",
            "rim_force_max": "N",
            "saturation_max_s": "s",
            "tracker_lost_max_s": "s",
            "path_max_m": "m",
            "retract_speed": "m/s",
        }
        for name, unit in units.items():
            value = f.real(getattr(self, name), f"safety.{name}", unit=unit, low=0.0, low_open=True)
            f.assign(self, name, value)
        f.within(self.rcm_max, "safety.rcm_max", unit="m", high=0.05, why="the port is 30 mm wide")
        f.within(
            self.retract_speed,
            "safety.retract_speed",
            unit="m/s",
            high=0.1,
            why="a retraction is slow and steady",
        )
        depth = f.real(self.port_depth_m, "safety.port_depth_m", unit="m", low=0.0, high=0.05)
        f.assign(self, "port_depth_m", depth)
        margin = f.real(
            self.joint_margin_deg, "safety.joint_margin_deg", unit="deg", low=0.0, high=10.0
        )
        f.assign(self, "joint_margin_deg", margin)

    def to_dict(self) -> dict[str, Any]:
        """The ``[safety]`` table."""
        return {a.name: getattr(self, a.name) for a in fields(self)}


@dataclass(frozen=True)
class RcmLoopSpec:
    """The RCM loop's trocar point.

    Attributes:
        estimate_fulcrum: Whether the loop estimates the trocar point online and follows it
            (default false: the registered port is used).
        method: ``"wall_force"`` (the point the measured wall force pulls the shaft toward,
            ``O_F = c + f / lambda`` at the crossing ``c`` of the shaft with the wall plane) or
            ``"lines"`` (the least-squares point nearest the recent shaft lines; undefined while
            the shaft does not turn).
        smoothing_s: Time constant of the estimate's low-pass filter [s], in [0, 1].
        ki: Integral gain of the loop's PI law on the measured RCM error [1/s], in [0, 100].
        tool_bandwidth: Bandwidth of the loop's estimate of the tool in the hand from the
            tracker [rad/s], in [0, 50]. The defaults (10/s, 8 rad/s) are the measured best
            with a perfect tracker; a noisy tracker needs less of both (its noise passes through
            both filters).
        error_source: What the PI law measures the RCM error of: ``"tracker"`` (the tracked
            shaft), ``"kinematics"`` (the shaft that the measured joints and the tool-in-hand
            estimate put in place: the tracker's noise then passes only through that estimate,
            and ``ki`` corrects the arm's tracking error from the joint sensors) or
            ``"adaptive"`` (default: the tracked shaft while the tracker's measured noise stays
            below the noise floor, else mostly the kinematic one, weighted by the trust in the
            tracker).
        tool_filter: The tool-in-hand estimate's filter: ``"alpha_beta"`` (position and rate,
            default) or ``"first_order"`` (position only: less of a noisy tracker's noise for
            the same bandwidth, a lag behind a steady creep).
        tool_noise_floor_m: Tracker noise of the tracked frame's position per axis [m], in
            [0, 0.01], up to which the tool-in-hand estimate runs at ``tool_bandwidth``; above
            it (a noisy tracker, measured from the estimate's own residuals) the bandwidth falls
            in inverse proportion to the noise. 0 (either floor): a fixed bandwidth.
        tool_noise_floor_rad: The same for the tracked frame's rotation [rad], in [0, 0.1].
        tool_creep_m_s: The grasp's creep rate of the tracked frame's position per axis [m/s],
            in [0, 0.01], against which a noisy tracker's estimate sets its bandwidth (the
            least lag plus noise); 0 (either creep): the bandwidth falls in inverse proportion
            to the noise.
        tool_creep_rad_s: The same for the tracked frame's rotation [rad/s], in [0, 0.1].
    """

    estimate_fulcrum: bool = False
    method: Literal["wall_force", "lines"] = "wall_force"
    smoothing_s: float = 0.0
    ki: float = 10.0
    tool_bandwidth: float = 8.0
    error_source: Literal["tracker", "kinematics", "adaptive"] = "adaptive"
    tool_filter: Literal["alpha_beta", "first_order"] = "alpha_beta"
    tool_noise_floor_m: float = NOISE_FLOOR[0]
    tool_noise_floor_rad: float = NOISE_FLOOR[1]
    tool_creep_m_s: float = CREEP[0]
    tool_creep_rad_s: float = CREEP[1]

    def __post_init__(self) -> None:
        """Validate (the message names ``rcm_loop.<key>``)."""
        f.assign(self, "ki", f.real(self.ki, "rcm_loop.ki", unit="1/s", low=0.0, high=100.0))
        bandwidth = f.real(
            self.tool_bandwidth, "rcm_loop.tool_bandwidth", unit="rad/s", low=0.0, high=50.0
        )
        f.assign(self, "tool_bandwidth", bandwidth)
        key = "rcm_loop.estimate_fulcrum"
        f.assign(self, "estimate_fulcrum", f.boolean(self.estimate_fulcrum, key))
        f.assign(self, "method", f.choice(self.method, "rcm_loop.method", FULCRUM_METHODS))
        smoothing = f.real(self.smoothing_s, "rcm_loop.smoothing_s", unit="s", low=0.0, high=1.0)
        f.assign(self, "smoothing_s", smoothing)
        source = f.choice(self.error_source, "rcm_loop.error_source", ERROR_SOURCES)
        f.assign(self, "error_source", source)
        kind = f.choice(self.tool_filter, "rcm_loop.tool_filter", TOOL_FILTERS)
        f.assign(self, "tool_filter", kind)
        for name, unit, high in (
            ("tool_noise_floor_m", "m", 0.01),
            ("tool_noise_floor_rad", "rad", 0.1),
            ("tool_creep_m_s", "m/s", 0.01),
            ("tool_creep_rad_s", "rad/s", 0.1),
        ):
            value = f.real(getattr(self, name), f"rcm_loop.{name}", unit=unit, low=0.0, high=high)
            f.assign(self, name, value)

    def to_dict(self) -> dict[str, Any]:
        """The ``[rcm_loop]`` table."""
        return {a.name: getattr(self, a.name) for a in fields(self)}


def parse_table(cls: type[Any], value: object, key: str) -> Any:
    """Build a flat spec from its table: the keys are the field names (others are refused)."""
    table = f.table(value, key)
    f.check_keys(table, [a.name for a in fields(cls)], key)
    return cls(**table)


__all__ = [
    "ERROR_SOURCES",
    "FULCRUM_METHODS",
    "TOOL_FILTERS",
    "RcmLoopSpec",
    "SafetySpec",
    "parse_table",
]
