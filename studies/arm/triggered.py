"""Where the moments part from the replay: the hand of a trial in which the field acts.

    python -m usooc_mj.studies.arm.triggered RESULTS_FOLDER

For every converged interior α of an arm sweep, replays its plan in MuJoCo without noise from m0
with ξ = 1 and with ξ = 0, and prints the difference of the two hands at T (mm) beside the predicted
one: Problem 1's first-order J_h D(T) / (α(1 − α)) (the conditional mean m + D Σ⁻¹ (ξ − μ) at ξ = 1
minus that at ξ = 0), or for a mixture (`--transcription mixture`) the hand at its ξ = 1 copy's mean
m_1(T) minus that at m_0(T); how far the noise-free ξ = 1 trial's hand ends from the predicted hand
given ξ = 1, as a fraction of the replayed displacement; and the ratio of the Monte Carlo sd of the
hand at T to the predicted one, with a 90 % bootstrap interval of each axis' ratio (400 resamples of
the sweep's trials, seed 0); and the ratio of the stratified Monte Carlo sd (`stratified_sd`: the
trials split by ξ, weighted by its probabilities rather than by how many drew each value) to the
predicted one. At small α (or 1 − α) a thousand trials draw a handful of one value, and the plain
sd follows that count: at α = 0.0027, 4 trials in the field where 2.7 are expected put it 14 %
above the stratified one (README, "The mixture"). For small α
the lateral sd is about √(α(1 − α)) times the triggered displacement, so the sd ratio follows the
ratio of the MuJoCo displacement to the first-order one; near α = 0.5 the linearisation sits
halfway between ξ = 0 and 1 and the two agree (README, "Results").
"""

import argparse

import numpy as np

from usooc_mj.montecarlo import replay_mujoco
from usooc_mj.noise import MotorNoise
from usooc_mj.problem import Bernoulli
from usooc_mj.results import StudyResults
from usooc_mj.studies import arm

BOOTSTRAP = 400


def first_order_displacement(system, solution, alpha: float):
    """Problem 1's hand at T with ξ = 1 minus with ξ = 0: J_h D(T) Σ⁻¹, Σ = α(1 − α), J_h the hand
    Jacobian at m(T) (m, (2,)); 0 < α < 1."""
    nq = system.nq
    (_,), (J,) = arm.hand_kinematics(system, solution.m[-1, :nq])
    return J @ solution.D[-1, :nq, 0] / (alpha * (1 - alpha))


def predicted_hands(system, solution, alpha: float):
    """The predicted hand at T given ξ = 1 and given ξ = 0 (m, (2, 2)): a mixture's copies, the hand at
    m_1(T) and at m_0(T); else Problem 1's first order, p(m(T)) + J_h D(T) (ξ − α) / (α(1 − α))."""
    nq = system.nq
    if solution.copies is not None:
        xi = list(solution.copies.xi[:, 0])
        return arm.hand_kinematics(system, np.stack([solution.copies.m[xi.index(v)][-1, :nq] for v in (1.0, 0.0)]))[0]
    (p,), _ = arm.hand_kinematics(system, solution.m[-1, :nq])
    shift = first_order_displacement(system, solution, alpha)
    return np.stack([p + (1 - alpha) * shift, p - alpha * shift])


def stratified_sd(samples, xi, values, weights):
    """The sd (d,) of a mixture from trials split by the value of ξ each drew: √(Σ_j p_j (s_j² +
    (x̄_j − x̄)²)), x̄ = Σ_j p_j x̄_j, with x̄_j and s_j² (ddof 1; 0 for a single trial) the mean and
    variance of the trials that drew values[j] and p_j = weights[j] its probability, in place of the
    fraction of trials that drew it. samples (n, d), xi (n,). Raises ValueError for a value of
    positive weight that no trial drew."""
    samples, xi = np.asarray(samples, float), np.asarray(xi, float)
    means, variances = [], []
    for value, weight in zip(values, weights):
        drew = samples[xi == value]
        if len(drew) == 0 and weight > 0:
            raise ValueError(f"no trial drew ξ = {value:g}, of probability {weight:g}")
        means.append(drew.mean(axis=0) if len(drew) else np.zeros(samples.shape[1]))
        variances.append(drew.var(axis=0, ddof=1) if len(drew) > 1 else np.zeros(samples.shape[1]))
    p, means, variances = np.asarray(weights, float), np.array(means), np.array(variances)
    mean = p @ means
    return np.sqrt(p @ (variances + (means - mean) ** 2))


def triggered_hands(system, solution):
    """Hand at T with ξ = 1 and with ξ = 0, noise-free from m(0), replayed in MuJoCo (m, (2, 2))."""
    nq, zero = system.nq, np.zeros((system.nx, system.nx))
    hands = [arm.hand_kinematics(system, replay_mujoco(system, MotorNoise(), solution, Bernoulli(xi),
                                                       solution.m[0], zero, 2, 0).final[:1, :nq])[0][0]
             for xi in (1.0, 0.0)]
    return np.stack(hands)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="an arm sweep's results folder (usooc study arm --out FOLDER)")
    args = parser.parse_args(argv)
    results = StudyResults(args.folder)
    system = arm.system(results.model_path if results.model_path.is_file() else None)
    rng = np.random.default_rng(0)
    print("| α | ξ = 1 minus ξ = 0, hand at T, MuJoCo: x, y (mm) | predicted (mm) | ξ = 1 trial from predicted, "
          "of the displacement | MC / predicted sd x, y | 90 % bootstrap, x; y | stratified MC / predicted sd x, y |")
    print("|---|---|---|---|---|---|---|")
    for alpha in results.alphas:
        record = results.record(alpha)
        if not 0 < alpha < 1 or not record["converged"]:
            continue
        sol = results.solution(alpha)
        predicted, replayed = predicted_hands(system, sol, alpha), triggered_hands(system, sol)
        shift, apart = predicted[0] - predicted[1], replayed[0] - replayed[1]
        miss = np.linalg.norm(replayed[0] - predicted[0]) / np.linalg.norm(apart)
        montecarlo = results.montecarlo(alpha)
        hands = arm.hand_kinematics(system, montecarlo.final[:, :system.nq])[0]
        sd_predicted = 1e-3 * np.array(record["montecarlo"]["hand_T_sd_predicted_mm"])  # `arm.replay_check`
        ratio = hands.std(axis=0, ddof=1) / sd_predicted
        boot = [hands[rng.integers(0, len(hands), len(hands))].std(axis=0, ddof=1) / sd_predicted
                for _ in range(BOOTSTRAP)]
        (lo_x, lo_y), (hi_x, hi_y) = np.percentile(boot, [5, 95], axis=0)
        strata = stratified_sd(hands, montecarlo.xi[:, 0], (0.0, 1.0), (1 - alpha, alpha)) / sd_predicted
        print(f"| {alpha:.4f} | {1e3 * apart[0]:.0f}, {1e3 * apart[1]:.0f} | {1e3 * shift[0]:.0f}, {1e3 * shift[1]:.0f} "
              f"| {100 * miss:.1f} % | {ratio[0]:.2f}, {ratio[1]:.2f} | {lo_x:.2f}-{hi_x:.2f}; {lo_y:.2f}-{hi_y:.2f} "
              f"| {strata[0]:.2f}, {strata[1]:.2f} |", flush=True)


if __name__ == "__main__":
    main()
