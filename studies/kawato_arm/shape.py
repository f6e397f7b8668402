"""What Fig 4's shape depends on, on Katayama & Kawato's arm (issue 39, item 3): the study's
problem with one thing changed at a time, swept over the order-10 Chebyshev α.

    python -m usooc_mj.studies.kawato_arm.shape [--settings NAME,NAME…] [--alphas A,B,…]

Settings (each against the study as it is; every value not named is the study's):
    as chosen       the study (ρ = 40 ms, w_e = 690, w_a = 1e-2, the field 1.5 N·s/m, the arm's noise)
    field × 4       F_x = 6 ξ ẏ
    w_e ÷ 10        endpoint variance weight 69
    w_e × 10        6.9e3 (the finite differences' floor stalls it: README, "Cost weights")
    ρ = 10 ms       the activation filter's time constant (the MJCF's dynprm, edited)
    ρ = 100 ms
    noise × 3       both motor-noise intensities tripled
    k0 ÷ 10         the muscles' stiffness at a = 0, 81.08 N/m instead of 810.8 (k1, b, r as written):
                    the passive joint stiffness a tenth of Katayama & Kawato's (the MJCF's bias and
                    gain constants, edited)
Each setting is solved along α from α = 0 (cold, through the study's N = 25 start), each α warm
from the one before it, under Problem 1, with the study's solver options; no replay. Prints per
setting and measure (the index mean a_f + a_e, the co-contraction mean min(a_f, a_e)) the values at
α = 0 and 0.5, whether it rises on both branches, the log fit's and the line's R² over the interior
α (`studies.arm.transcriptions.shape`), the largest backward excursion of the mean hand path and
the seconds of solving. 2-4 minutes a setting on two cores (README, "What the shape depends on").
"""

import argparse
import tempfile
import time
from pathlib import Path

import mujoco

from usooc_mj.noise import MotorNoise
from usooc_mj.solver import solve
from usooc_mj.studies import arm, kawato_arm
from usooc_mj.studies.arm.transcriptions import shape
from usooc_mj.studies.toy import chebyshev_extrema

SETTINGS = {  # name → changes: field (N·s/m), w_e, rho (s), noise factor, k0 factor
    "as chosen": {},
    "field × 4": {"field": 4 * arm.FIELD_GAIN},
    "w_e ÷ 10": {"w_e": kawato_arm.W_ENDPOINT / 10},
    "w_e × 10": {"w_e": kawato_arm.W_ENDPOINT * 10},
    "ρ = 10 ms": {"rho": 0.01},
    "ρ = 100 ms": {"rho": 0.1},
    "noise × 3": {"noise": 3.0},
    "k0 ÷ 10": {"k0": 0.1},
}
K0 = 810.8  # N/m, the muscles' stiffness at a = 0 (mjmodels/kawato_arm.xml)


def edited_model(changes, folder: Path) -> Path:
    """kawato_arm.xml with the activation time constant (dynprm[0]) set to changes["rho"] s and the
    stiffness at a = 0 scaled by changes["k0"] where they are given, written into `folder`. With
    k0 → f·k0 the force's terms in k0 (MJCF header, "IN MJCF") become biasprm[0] = −f k0 c,
    biasprm[1] = −f k0 and gainprm[0] = −k1 c − f k0 r, with the muscle's c = A q0 = biasprm[0]/biasprm[1]
    and r = gainprm[3]/gainprm[1]."""
    spec = mujoco.MjSpec.from_file(str(kawato_arm.mjcf()))
    for actuator in spec.actuators:
        if "rho" in changes:
            actuator.dynprm[0] = changes["rho"]
        if "k0" in changes:
            f, k1 = changes["k0"], -actuator.gainprm[1]
            c, r = actuator.biasprm[0] / actuator.biasprm[1], actuator.gainprm[3] / actuator.gainprm[1]
            actuator.biasprm[0], actuator.biasprm[1] = -f * K0 * c, -f * K0
            actuator.gainprm[0] = -k1 * c - f * K0 * r
    path = folder / "kawato_arm_edited.xml"
    path.write_text(spec.to_xml())
    return path


def problem(alpha, changes, model):
    """The study's Problem 1 at α with `changes` (SETTINGS) on the MJCF `model`."""
    noise = arm.NOISE
    if "noise" in changes:
        k = changes["noise"]
        noise = MotorNoise(act_additive=k * noise.act_additive, ctrl_multiplicative=k * noise.ctrl_multiplicative)
    system = arm.system(model, field_gain=changes.get("field", arm.FIELD_GAIN))
    return arm.reach_problem(system, alpha, arm.T, arm.N, noise, False, kawato_arm.W_ACCELERATION,
                             changes.get("w_e", kawato_arm.W_ENDPOINT), eps2=arm.SECOND_DIFFERENCE_STEP)


def sweep(alphas, changes, model):
    """Records {alpha, converged, iterations, seconds, mean_stiffness, mean_cocontraction,
    hand_backward_mm} along `alphas`, each warm from the α before it where that converged."""
    plant = arm.plant(model)
    records, previous = [], None
    for alpha in alphas:
        p = problem(alpha, changes, model)
        start = time.perf_counter()
        sol = solve(p, warm_start=previous, guess=arm.guess(p), ipopt=dict(kawato_arm.STUDY.solver.solver_options),
                    coarse_nodes=arm.COARSE_N, max_iter=kawato_arm.STUDY.solver.max_iter)
        record = {"alpha": alpha, "converged": sol.converged, "iterations": sol.iterations,
                  "seconds": time.perf_counter() - start}
        if sol.converged:
            record.update({k: v for k, v in plant.metrics(sol).items()
                           if k in ("mean_stiffness", "mean_cocontraction", "hand_backward_mm")})
            previous = sol
        records.append(record)
    return records


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", default=",".join(SETTINGS), help="comma-separated names of SETTINGS")
    parser.add_argument("--alphas", default=None, help="comma-separated α (default: the order-10 Chebyshev extrema)")
    args = parser.parse_args(argv)
    alphas = chebyshev_extrema(10) if args.alphas is None else tuple(float(a) for a in args.alphas.split(","))
    print("| setting | measure | converged | at α = 0 | at α = 0.5 | rises on both branches | R² log | R² line "
          "| better fit | backward (mm) | solving (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for name in args.settings.split(","):
            changes = SETTINGS[name]
            edited = "rho" in changes or "k0" in changes
            model = edited_model(changes, Path(folder)) if edited else kawato_arm.mjcf()
            records = sweep(alphas, changes, model)
            done = [r for r in records if r["converged"]]
            by_alpha = {r["alpha"]: r for r in done}
            for key in ("mean_stiffness", "mean_cocontraction"):
                at = [f"{by_alpha[a][key]:.4f}" if a in by_alpha else "—"
                      for a in (0.0, min(alphas, key=lambda a: abs(a - 0.5)))]
                s = shape(done, key) if len(done) >= 4 else None
                cells = ("—",) * 4 if s is None else (
                    "yes" if s["rises"] else "no", f"{s['r2_log']:.3f}", f"{s['r2_line']:.3f}",
                    "log" if s["r2_log"] > s["r2_line"] else "line")
                print(f"| {name} | {key} | {len(done)}/{len(records)} | {at[0]} | {at[1]} | " + " | ".join(cells)
                      + f" | {max((r['hand_backward_mm'] for r in done), default=float('nan')):.1f} "
                      f"| {sum(r['seconds'] for r in records):.0f} |", flush=True)


if __name__ == "__main__":
    main()
