"""A family of MuJoCo muscle models drawn by a seed, each with its study file, and a runner that
solves every model's sweep cold and replays it (issue 36, point 2).

    python benchmarks/muscle_family.py --seeds 0-29 [--alphas 0,0.5,1] [--rollouts 2000] [--nodes 50]
                                       [--max-iter N] [--out DIR] [--workers N]

Each model (`generate(seed)`) is a planar chain of 1-3 hinges driven by 2-8 MuJoCo `<muscle>`
actuators in antagonist pairs, written as MuJoCo writes them: `tendon`, `force`, `timeconst` and
ctrlrange="0 1" only, so tausmooth is 0 (the switch of time constants at u = a), MuJoCo's default
force curves, and length ranges computed by the compiler. Per seed: fixed tendons (joint
coefficients = moment arms) or spatial tendons through sites; gravity off (a horizontal-plane arm)
or on (a vertical plane, starting from the hanging passive rest); segment lengths, masses,
inertias, moment arms, F0 and time constants drawn from the ranges below. The study: every hinge
moves 0.3-0.6 rad (either way) in 0.5 s and ends at rest, from its passive rest, while a joint
torque on one hinge acts from T/2 with probability α; MyoSuite elbow's noise
(studies/myo_elbow.toml: act_additive 2e-4, ctrl_multiplicative 2e-2) and costs (effort 1, terminal
variance weights 100 on qpos and 1 on qvel per hinge); no `[solver]` table.

The runner writes each model and its study under --out (default results/muscle_family/seed_NN),
runs `usooc_mj.sweep.run` on it with warm_start=False (the path of `usooc study study.toml
--no-warm-start`), and prints one row per model and α: the draw, the solve (converged, iterations,
seconds) and the disturbed hinge at T predicted against sampled (sd ratio, mean offset in
predicted sd; the sweep record's `agreement` where present). A model that raises is a row saying
so, never the end of the run. The last lines give the bar's figures: the share converged, the share
of those with the sd within 10 % and the mean within half a predicted sd, and the count of NaN or
tracebacks.

RANGES (each drawn uniformly by numpy.random.default_rng(seed)):
  segments    length 0.20-0.35 m; mass 1.0-2.0 kg (Winter 2009, Biomechanics and Motor Control of
              Human Movement, Table 4.1: upper arm 2.8 %, forearm 1.6 % of body mass, 1.1-2.0 kg
              for a 70 kg adult; Li & Todorov 2004 via mjmodels/arm.xml: 1.4 and 1.0 kg); centre
              of mass at 0.40-0.48 of the length (Winter: 0.436, 0.430); radius of gyration about
              it 0.28-0.33 of the length (Winter: 0.322, 0.303); joint damping 0.05 N·m·s/rad (Li &
              Todorov's joint viscosity, as in mjmodels/six_muscle_arm.xml).
  moment arms 1-4 cm at the start posture (Holzbaur, Murray & Delp 2005, elbow and shoulder
              muscles 1-5 cm; the six-muscle arm's 2.0-3.2 cm).
  F0          150-700 N (Van Wouwe, Ting & De Groote 2022, Table 3: 159-700 N); with gravity on,
              every F0 of a model raised by one factor where needed so that at the target posture
              the muscles pulling against gravity on each hinge hold twice its gravity torque at
              full activation (GRAVITY_MARGIN; over seeds 0-29 the factor is 1-5.3, the most a
              3-hinge chain held near horizontal).
  timeconst   activation 0.008-0.015 s, deactivation 0.03-0.06 s, around MuJoCo's default
              (0.01, 0.04) (Millard et al. 2013, MuJoCo's muscle model).
  disturbance 2-8 % of the weakest muscle's isometric torque on the hinge it acts on, either sign
              (MyoSuite's elbow: 0.25 N·m is 2.2 % of its weakest muscle's 11.4 N·m; the issue's
              20-40 % was tried as a first reading: DISTURBANCE_FRACTION sets it).
  joints      ±60° about the start; the reach 0.3-0.6 rad per hinge.
The timestep is 2 ms (MuJoCo's gallery; 5 steps per 10 ms interval at the study's N = 50).

Measured on this tree, not yet the bar (docs/solver.md, "Pulsed muscles on generated models", has
the table): over the one-hinge seeds 11, 14, 21, 23 and 27 at N = 50, α = 0 and 1 converge on the
fixed-tendon models and replay within the bar (sd within 7 %, mean within 0.35 sd); the spatial seed
21 converges but its sd is 25-29 % above the prediction; α = 0.5 converges on none. The 2-3-hinge
models take 0.4-2 s an iteration over 1000-1500 iterations, so the 30 seeds were not run.
"""

import argparse
import concurrent.futures
import dataclasses
import json
import math
import sys
import time
import traceback
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

DURATION = 0.5                  # s
NODES = 50                      # h = 10 ms
TIMESTEP = 0.002                # s, divides h
ALPHAS = (0.0, 0.5, 1.0)
ROLLOUTS = 2000
JOINT_RANGE = math.radians(60)  # ± about the start posture (q = 0)
LENGTH = (0.20, 0.35)           # m
MASS = (1.0, 2.0)               # kg
COM_FRACTION = (0.40, 0.48)
GYRATION_FRACTION = (0.28, 0.33)
DAMPING = 0.05                  # N·m·s/rad
MOMENT_ARM = (0.01, 0.04)       # m
FORCE = (150.0, 700.0)          # N
TAU_ACT = (0.008, 0.015)        # s
TAU_DEACT = (0.03, 0.06)        # s
REACH = (0.3, 0.6)              # rad
DISTURBANCE_FRACTION = (0.02, 0.08)
GRAVITY_MARGIN = 2.0            # the antigravity muscles hold this many times the target's gravity torque
MAX_PAIRS = 4                   # at most 8 muscles
NOISE = {"act_additive": 2e-4, "ctrl_multiplicative": 2e-2}
INITIAL_ACT = 0.0               # the smallest ctrl, held at the passive rest (the elbow study: its ctrl minimum)
KINDS = ("fixed", "spatial", "gravity", "no_gravity")


@dataclasses.dataclass
class MuscleModel:
    """One drawn model: `mjcf` (model.xml's text), `study` (study.toml's text, naming
    "model.xml" beside it) and `description` (hinges, muscles, tendon kind, gravity, the drawn
    values)."""
    seed: int
    mjcf: str
    study: str
    description: dict


def _u(rng, lo_hi):
    return float(rng.uniform(*lo_hi))


def _draw(seed: int) -> dict:
    """Every drawn value of a seed's model, before F0 is raised to hold gravity."""
    rng = np.random.default_rng(seed)
    hinges = int(rng.integers(1, 4))
    tendon = "fixed" if rng.random() < 0.5 else "spatial"
    gravity = bool(rng.random() < 0.5)
    links = []
    for _ in range(hinges):
        length = _u(rng, LENGTH)
        links.append(dict(length=length, mass=_u(rng, MASS), com=_u(rng, COM_FRACTION) * length,
                          gyration=_u(rng, GYRATION_FRACTION) * length))
    # one antagonist pair per hinge, and up to MAX_PAIRS in all: another on a random hinge, or a
    # two-joint pair across neighbouring hinges
    pairs = [(j,) for j in range(hinges)]
    extra = int(rng.integers(0, min(2, MAX_PAIRS - hinges) + 1))
    for _ in range(extra):
        if hinges >= 2 and rng.random() < 0.5:
            j = int(rng.integers(0, hinges - 1))
            pairs.append((j, j + 1))
        else:
            pairs.append((int(rng.integers(0, hinges)),))
    muscles = []
    for p, crossed in enumerate(pairs):
        for role, sign in (("F", 1.0), ("E", -1.0)):  # flexor: positive torque about its hinges
            muscles.append(dict(name=f"{role}{p}_{''.join(f'j{j}' for j in crossed)}", pair=p, sign=sign,
                                joints=list(crossed), arms=[_u(rng, MOMENT_ARM) for _ in crossed],
                                force=_u(rng, FORCE), timeconst=[_u(rng, TAU_ACT), _u(rng, TAU_DEACT)]))
    reach = [float(rng.choice([-1.0, 1.0])) * _u(rng, REACH) for _ in range(hinges)]
    disturbed = int(rng.integers(0, hinges))
    fraction = _u(rng, DISTURBANCE_FRACTION) * float(rng.choice([-1.0, 1.0]))
    return dict(seed=seed, hinges=hinges, tendon=tendon, gravity=gravity, links=links, muscles=muscles,
                reach=reach, disturbed=disturbed, disturbance_fraction=fraction)


def _fmt(x) -> str:
    return f"{x:.6g}"


def _joint(j):
    return f"j{j}"


def _mjcf(d: dict) -> str:
    """The MJCF of a draw. The chain's links lie along their body's x at q = 0, each hinge about its
    body's z. Gravity off: the chain in the horizontal plane (z up), gravity="0 0 0" besides, so
    that no posture is favoured; gravity on: the base turned so that x points down, the chain
    hanging at q = 0 and moving in the vertical x-z plane."""
    hinges, links = d["hinges"], d["links"]
    lines = [f'<mujoco model="muscle_family_{d["seed"]}">',
             '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
             f'  <option timestep="{TIMESTEP}"' + ('' if d["gravity"] else ' gravity="0 0 0"') + '>',
             '    <flag contact="disable"/>', '  </option>',
             '  <default>',
             f'    <joint type="hinge" axis="0 0 1" damping="{DAMPING}" range="{-JOINT_RANGE:.6f} {JOINT_RANGE:.6f}"/>',
             '    <geom contype="0" conaffinity="0" rgba=".5 .1 .1 1"/>',
             '    <site size="0.005"/>',
             '    <tendon width="0.003" rgba=".8 .2 .2 1"/>',
             '  </default>', '  <worldbody>']
    base = '0 0 -1 1 0 0' if d["gravity"] else '1 0 0 0 1 0'
    lines.append(f'    <body name="base" xyaxes="{base}">')
    spatial = d["tendon"] == "spatial"
    sites: Dict[int, List[str]] = {j: [] for j in range(-1, hinges)}  # body index (−1: base) → site lines
    paths = {}
    if spatial:
        for m in d["muscles"]:
            path = []
            side = m["sign"]  # flexor sites on +y, extensor on −y
            for k, (j, r) in enumerate(zip(m["joints"], m["arms"])):
                parent_x = links[j - 1]["length"] if j > 0 else 0.0
                # the segment crossing hinge j runs from (−r, ±r) in front of it on the parent to
                # (r, ±r) past it on the child: moment arm r at q = 0, r cos(π/4 − q/2)·√2 over q
                # (0.37 r at −60° to 1.37 r at +60° for a flexor), never 0 inside ±90°
                if k == 0:
                    reach_back = 0.1 if j == 0 else 0.5 * links[j - 1]["length"]
                    sites[j - 1].append((f"{m['name']}_o", parent_x - reach_back, side * r))
                    path.append(f"{m['name']}_o")
                sites[j - 1].append((f"{m['name']}_p{j}", parent_x - r, side * r))
                sites[j].append((f"{m['name']}_d{j}", r, side * r))
                path += [f"{m['name']}_p{j}", f"{m['name']}_d{j}"]
            last = m["joints"][-1]
            sites[last].append((f"{m['name']}_i", 0.25 * links[last]["length"], side * m["arms"][-1]))
            path.append(f"{m['name']}_i")
            paths[m["name"]] = path

    def site_lines(body, indent):
        return [f'{indent}<site name="{n}" pos="{_fmt(x)} {_fmt(y)} 0"/>' for n, x, y in sites[body]]

    lines += site_lines(-1, "      ")
    indent = "      "
    for j, link in enumerate(links):
        pos = "0 0 0" if j == 0 else f'{_fmt(links[j - 1]["length"])} 0 0'
        izz = link["mass"] * link["gyration"] ** 2
        lines += [f'{indent}<body name="link{j}" pos="{pos}">',
                  f'{indent}  <joint name="{_joint(j)}"/>',
                  f'{indent}  <inertial pos="{_fmt(link["com"])} 0 0" mass="{_fmt(link["mass"])}" '
                  f'diaginertia="{_fmt(0.1 * izz)} {_fmt(izz)} {_fmt(izz)}"/>',
                  f'{indent}  <geom type="capsule" fromto="0 0 0 {_fmt(link["length"])} 0 0" size="0.02"/>']
        lines += site_lines(j, indent + "  ")
        if j == hinges - 1:
            lines.append(f'{indent}  <site name="tip" pos="{_fmt(link["length"])} 0 0"/>')
        indent += "  "
    for j in reversed(range(hinges)):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += ['    </body>', '  </worldbody>', '  <tendon>']
    for m in d["muscles"]:
        if spatial:
            lines.append(f'    <spatial name="{m["name"]}">')
            lines += [f'      <site site="{s}"/>' for s in paths[m["name"]]]
            lines.append('    </spatial>')
        else:  # length = Σ coef q: a flexor shortens as its hinges flex (coef −r)
            lines.append(f'    <fixed name="{m["name"]}">')
            lines += [f'      <joint joint="{_joint(j)}" coef="{_fmt(-m["sign"] * r)}"/>'
                      for j, r in zip(m["joints"], m["arms"])]
            lines.append('    </fixed>')
    lines += ['  </tendon>', '  <actuator>']
    for m in d["muscles"]:
        lines.append(f'    <muscle name="{m["name"]}" tendon="{m["name"]}" force="{_fmt(m["force"])}" '
                     f'timeconst="{_fmt(m["timeconst"][0])} {_fmt(m["timeconst"][1])}" ctrlrange="0 1"/>')
    lines += ['  </actuator>', '</mujoco>', '']
    return "\n".join(lines)


def _compile(mjcf: str):
    import mujoco

    return mujoco.MjModel.from_xml_string(mjcf)


def gravity_torques(m, qpos) -> np.ndarray:
    """The joint torques gravity exerts at rest at `qpos` (−qfrc_bias at qvel 0), N·m."""
    import mujoco

    data = mujoco.MjData(m)
    data.qpos[:] = qpos
    mujoco.mj_forward(m, data)
    return -data.qfrc_bias.copy()


def muscle_torques(d: dict) -> np.ndarray:
    """(hinges,) the isometric torque F0·r of the weakest muscle crossing each hinge at q = 0, N·m."""
    weakest = np.full(d["hinges"], np.inf)
    for m in d["muscles"]:
        for j, r in zip(m["joints"], m["arms"]):
            weakest[j] = min(weakest[j], m["force"] * r)
    return weakest


def isometric_torques(m, qpos) -> np.ndarray:
    """(muscles, hinges): each muscle's joint torques at full activation, at rest at `qpos` (its
    force-length factor there and its passive force included), N·m."""
    import mujoco

    data = mujoco.MjData(m)
    out = np.zeros((m.nu, m.nv))
    for i in range(m.nu):
        data.qpos[:], data.qvel[:], data.act[:] = qpos, 0.0, 0.0
        data.act[i] = 1.0
        mujoco.mj_forward(m, data)
        out[i] = data.qfrc_actuator
    return out


def _hold_gravity(d: dict) -> None:
    """Raise every F0 by one factor where, at the target posture, the muscles pulling against
    gravity on a hinge hold less than GRAVITY_MARGIN times its gravity torque at full activation
    (so that they hold it at ≤ 1/GRAVITY_MARGIN of their strength)."""
    d["force_scale"] = 1.0
    if not d["gravity"]:
        return
    m = _compile(_mjcf(d))
    gravity = gravity_torques(m, d["reach"])
    torques = isometric_torques(m, d["reach"])
    holding = np.where(np.sign(torques) == -np.sign(gravity), np.abs(torques), 0.0).sum(axis=0)
    scale = max(1.0, float(np.max(GRAVITY_MARGIN * np.abs(gravity) / holding)))
    for mu in d["muscles"]:
        mu["force"] *= scale
    d["force_scale"] = scale
    d["gravity_torque_target"] = gravity.tolist()


def _rest(mjcf: str):
    """The passive rest of the model as `usooc check` finds it (usooc_mj.check.passive_rest: every
    ctrl at its smallest, from qpos0 = 0)."""
    from usooc_mj.check import passive_rest

    rest = passive_rest(_compile(mjcf))
    if not rest.settled:
        raise RuntimeError(f"the model did not settle at a passive rest: qvel {rest.qvel}")
    return rest.qpos


def _study(d: dict, rest) -> str:
    names = [m["name"] for m in d["muscles"]]
    joints = [_joint(j) for j in range(d["hinges"])]
    table = lambda values: "{ " + ", ".join(f"{k} = {v}" for k, v in values) + " }"  # noqa: E731
    target = [q + dq for q, dq in zip(rest, d["reach"])]
    hinge = _joint(d["disturbed"])
    pairs = [[a["name"], b["name"]] for a, b in zip(d["muscles"][::2], d["muscles"][1::2])]
    return "\n".join([
        f"# Drawn by benchmarks/muscle_family.py, seed {d['seed']}: {d['hinges']} hinge(s), "
        f"{len(names)} muscles, {d['tendon']} tendons, gravity {'on' if d['gravity'] else 'off'}.",
        'model = "model.xml"', f"duration = {DURATION}", f"nodes = {NODES}",
        f"alphas = {list(ALPHAS)}", f"rollouts = {ROLLOUTS}",
        "antagonists = [" + ", ".join(f'["{a}", "{b}"]' for a, b in pairs) + "]", "",
        "[initial]                    # the passive rest (usooc check), at rest",
        "qpos = " + table((j, f"{q:.6f}") for j, q in zip(joints, rest)),
        "act = " + table((n, INITIAL_ACT) for n in names), "sd = 1e-3", "",
        "[target]", "qpos = " + table((j, f"{q:.6f}") for j, q in zip(joints, target)),
        "qvel = " + table((j, "0.0") for j in joints), "",
        "[disturbance]",
        f'joint_force = {{ joint = "{hinge}", amplitude = {d["disturbance"]:.6g}, onset = {DURATION / 2} }}', "",
        "[noise]"] + [f"{k} = {v}" for k, v in NOISE.items()] + ["",
        "[cost]", "effort = 1.0",
        "terminal = { qpos = " + table((j, "100.0") for j in joints) + ", qvel = "
        + table((j, "1.0") for j in joints) + " }", "",
        "[outcome]", f'state = "{hinge}"', ""])


def generate(seed: int) -> MuscleModel:
    """The model and study of `seed` (deterministic: the same seed gives the same texts)."""
    d = _draw(seed)
    _hold_gravity(d)
    d["disturbance"] = float(d["disturbance_fraction"] * muscle_torques(d)[d["disturbed"]])
    mjcf = _mjcf(d)
    rest = _rest(mjcf)
    d["rest"] = [float(q) for q in rest]
    description = {k: d[k] for k in ("seed", "hinges", "tendon", "gravity", "links", "muscles", "reach",
                                     "disturbed", "disturbance_fraction", "disturbance", "force_scale", "rest")}
    description["n_muscles"] = len(d["muscles"])
    description["two_joint"] = sum(len(m["joints"]) > 1 for m in d["muscles"])
    description["weakest_torque"] = muscle_torques(d).tolist()
    return MuscleModel(seed, mjcf, _study(d, rest), description)


def write(model: MuscleModel, folder) -> Path:
    """Write `model.xml` and `study.toml` into `folder` (made if missing); returns the toml's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "model.xml").write_text(model.mjcf)
    (folder / "description.json").write_text(json.dumps(model.description, indent=1))
    path = folder / "study.toml"
    path.write_text(model.study)
    return path


def is_kind(model: MuscleModel, kind: str) -> bool:
    d = model.description
    return {"fixed": d["tendon"] == "fixed", "spatial": d["tendon"] == "spatial", "gravity": d["gravity"],
            "no_gravity": not d["gravity"]}[kind]


def seed_of_kind(kind: str, seeds=range(30)) -> int:
    """The seed of the smallest model (fewest hinges, then muscles, then the lowest seed) of `kind`:
    "fixed" or "spatial" (its tendons), "gravity" or "no_gravity"."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    sizes = [(d["hinges"], d["n_muscles"], seed) for seed in seeds
             for model in [generate(seed)] if is_kind(model, kind) for d in [model.description]]
    if not sizes:
        raise LookupError(f"no seed in {seeds} gives a {kind} model")
    return min(sizes)[2]


# -- the runner --------------------------------------------------------------------------------------

def _stats(record: dict, key: str) -> dict:
    """Predicted and sampled mean and sd of `key` at T, sd ratio and mean offset in predicted sd."""
    pred, mc = record.get("predicted") or {}, record.get("montecarlo") or {}
    out = dict(pred_mean=pred.get(f"{key}_T_mean"), pred_sd=pred.get(f"{key}_T_sd"),
               mc_mean=mc.get(f"{key}_T_mean"), mc_sd=mc.get(f"{key}_T_sd"), ratio=None, offset=None)
    agreement = record.get("agreement") or {}
    if agreement.get("sd_ratio") is not None:
        out.update(ratio=agreement["sd_ratio"], offset=agreement.get("mean_offset_sd"))
    elif None not in (out["pred_sd"], out["mc_sd"], out["pred_mean"], out["mc_mean"]) and out["pred_sd"] > 0:
        out.update(ratio=out["mc_sd"] / out["pred_sd"], offset=(out["mc_mean"] - out["pred_mean"]) / out["pred_sd"])
    return out


def run_model(seed: int, out: str, alphas, rollouts: int, nodes: int, max_iter: Optional[int]) -> dict:
    """Generate, write and sweep one seed cold; never raises: {seed, description, rows, error}."""
    result = dict(seed=seed, alphas=list(alphas), description=None, rows=[], error=None)
    try:
        model = generate(seed)
        result["description"] = {k: model.description[k] for k in ("hinges", "n_muscles", "tendon", "gravity")}
        path = write(model, Path(out) / f"seed_{seed:02d}")
        from usooc_mj.resolve import resolve
        from usooc_mj.sweep import run

        study = resolve(str(path))
        records = run(study, path.parent / "results", alphas=list(alphas), rollouts=rollouts, seed=study.seed,
                      nodes=nodes, max_iter=max_iter, warm_start=False, progress=lambda msg: None)
        key = study.outcome.key
        for r in records:
            result["rows"].append(dict(alpha=r["alpha"], converged=bool(r["converged"]),
                                       status=r.get("solver_status"), iterations=r.get("iterations"),
                                       seconds=r.get("solve_time_s"), **_stats(r, key)))
    except Exception:  # noqa: BLE001 — one model's failure is a row, not the end of the run
        result["error"] = traceback.format_exc()
    return result


def _num(v, spec):
    return "—" if v is None else format(v, spec)


def _bad(v) -> bool:
    return v is not None and not math.isfinite(v)


def print_table(results, file=sys.stdout) -> dict:
    """One row per model and α (a model that raised: one row, counted as failed at each of its α),
    then the bar's figures (returned as a dict)."""
    head = ("seed", "hinges", "muscles", "tendon", "gravity", "α", "conv", "iter", "solve s", "pred sd",
            "sampled sd", "sd ratio", "offset/sd")
    print(" | ".join(head), file=file)
    total = converged = within = nan_or_traceback = 0
    for res in results:
        d = res["description"] or {}
        lead = (f"{res['seed']:4d} | {_num(d.get('hinges'), 'd'):>6} | {_num(d.get('n_muscles'), 'd'):>7} | "
                f"{d.get('tendon', '—'):>7} | {('on' if d.get('gravity') else 'off') if d else '—':>7}")
        if res["error"] is not None:
            nan_or_traceback += 1
            last = res["error"].strip().splitlines()[-1]
            print(f"{lead} | TRACEBACK: {last}", file=file)
            total += len(res.get("alphas") or [None])  # every α of the model failed
            continue
        for r in res["rows"]:
            total += 1
            nan = any(_bad(r[k]) for k in ("pred_mean", "pred_sd", "mc_mean", "mc_sd"))
            nan_or_traceback += nan
            ok = r["converged"] and not nan
            converged += ok
            good = ok and r["ratio"] is not None and abs(r["ratio"] - 1) <= 0.1 and abs(r["offset"]) <= 0.5
            within += good
            print(f"{lead} | {r['alpha']:.2f} | {'yes' if r['converged'] else 'NO':>4} | "
                  f"{_num(r['iterations'], 'd'):>5} | {_num(r['seconds'], '.1f'):>7} | {_num(r['pred_sd'], '.4g'):>8} | "
                  f"{_num(r['mc_sd'], '.4g'):>10} | {_num(r['ratio'], '.3f'):>8} | {_num(r['offset'], '+.3f'):>9}"
                  + (" | NaN" if nan else "") + ("" if r["converged"] else f" | {r['status']}"), file=file)
    share = lambda a, b: f"{a}/{b} = {100 * a / b:.0f} %" if b else f"{a}/0"  # noqa: E731
    print(f"\nconverged: {share(converged, total)} of the model-α runs (bar ≥ 90 %)", file=file)
    print(f"of those, sd within 10 % and mean within ½ predicted sd: {share(within, converged)} (bar ≥ 90 %)",
          file=file)
    print(f"NaN or traceback: {nan_or_traceback} (bar 0)", file=file)
    return dict(total=total, converged=converged, within=within, nan_or_traceback=nan_or_traceback)


def parse_seeds(text: str) -> List[int]:
    """"0-29", "3", "1,4,7-9" → the seeds."""
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.strip().partition("-")
        seeds += list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]
    return seeds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", default="0-29", help="seeds, e.g. 0-29 or 1,4,7-9 (default 0-29)")
    parser.add_argument("--alphas", default=",".join(map(str, ALPHAS)), help="comma-separated α (0,0.5,1)")
    parser.add_argument("--rollouts", type=int, default=ROLLOUTS, help="Monte Carlo trials per α (2000)")
    parser.add_argument("--nodes", type=int, default=NODES, help="collocation intervals (50)")
    parser.add_argument("--max-iter", type=int, help="Ipopt's iteration limit (default: the engine's)")
    parser.add_argument("--out", default="results/muscle_family", help="folder of the models and their results")
    parser.add_argument("--workers", type=int, default=1, help="models solved in parallel processes (1)")
    args = parser.parse_args(argv)
    seeds, alphas = parse_seeds(args.seeds), [float(a) for a in args.alphas.split(",")]
    job = dict(out=args.out, alphas=alphas, rollouts=args.rollouts, nodes=args.nodes, max_iter=args.max_iter)
    start = time.perf_counter()
    if args.workers <= 1:
        results = []
        for seed in seeds:
            results.append(run_model(seed, **job))
            print(f"seed {seed} done ({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    else:
        with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
            futures = {seed: pool.submit(run_model, seed, **job) for seed in seeds}
            results = []
            for seed in seeds:
                try:
                    results.append(futures[seed].result())
                except Exception:  # noqa: BLE001 — a worker that died is a row too
                    results.append(dict(seed=seed, alphas=alphas, description=None, rows=[],
                                        error=traceback.format_exc()))
    print_table(results)
    print(f"wall time {time.perf_counter() - start:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
