"""Pivot with the RCM loop: pick, carry and pivot the instrument about port F2, then report.

The physics task is a list of phases; this runs the first four (home, pick, transport, the task
at the port) of rp3b with the adaptive RCM loop and prints the true RCM error of each sub-phase,
read from the simulated instrument and the port's trocar point (about 40 s).

Run: ``python examples/03_pivot_with_the_rcm_loop.py``
"""

from __future__ import annotations

from trocar.scenario import load_scenario, resolve_scenario
from trocar.sim import SceneModel
from trocar.task.phases import Pick, RcmTask, StartAtHome, Transport
from trocar.task.physics import run_physics
from trocar.task.run import true_fulcrum
from trocar.task.writer import metrics_of


def main() -> None:
    """Run the phases and print the RCM error per sub-phase."""
    scenario = load_scenario(resolve_scenario("rp3b"))
    fulcrum = true_fulcrum(SceneModel(), scenario)
    phases = (StartAtHome(), Pick(), Transport(), RcmTask())
    record = run_physics(scenario, phases=phases, fulcrum=fulcrum)
    print(f"status: {record.status}" + (f" ({record.failure})" if record.failure else ""))
    e_rcm = metrics_of(record).e_rcm
    phase = record.log["phase"]
    for name in ("insertion", "pivot", "still", "pivot_reverse", "retraction"):
        e = e_rcm[phase == name]
        if e.size:
            print(f"{name:>13}: RCM error mean {e.mean():.3e} m, max {e.max():.3e} m, n = {e.size}")


if __name__ == "__main__":
    main()
