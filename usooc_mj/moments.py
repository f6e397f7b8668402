"""The USOOC moment equations (Berret et al. 2024, Problem 1), in the paper's symbols.

    m' = f(m, u, t; μ)                               m(0) = m0
    P' = A P + P Aᵀ + G Gᵀ + C Dᵀ + D Cᵀ            P(0) = P0          (Eq. 3)
    D' = A D + C Σ                                   D(0) = 0
    A = ∂f/∂x, C = ∂f/∂ξ, G = diffusion, all at (m, u, t; μ)            (Eq. 4)

P and D are the blocks of the covariance S = [[P, D], [Dᵀ, Σ]] of the augmented state (x, ξ), whose
drift Jacobian is Ā = [[A, C], [0, 0]] and diffusion Ḡ = [G; 0]: Eq. 3 is the Lyapunov equation
S' = Ā S + S Āᵀ + Ḡ Ḡᵀ. It is discretised with the trapezoidal rule in the form of Gillis & Diehl
(2013; S1 text of Van Wouwe et al. 2022, Eq. 13-16):

    (I − h/2 Ā₁) S₁ (I − h/2 Ā₁)ᵀ = (I + h/2 Ā₀) S₀ (I + h/2 Ā₀)ᵀ + h/2 (Ḡ₀Ḡ₀ᵀ + Ḡ₁Ḡ₁ᵀ),

so S₁ = M (…) Mᵀ with M = (I − h/2 Ā₁)⁻¹ is a congruence of a positive semidefinite matrix: every
P that satisfies the collocation constraints is symmetric positive semidefinite for any step h and
any A, with no Cholesky factor and its sign ambiguity. The D block of this equation is exactly the
trapezoidal rule for D'; the P block adds h²/4 terms to it (second order, as the trapezoid).

The functions take and return CasADi matrices (SX, MX or DM; NumPy arrays are accepted), except
`conditional_means`, which reads a solved trajectory in NumPy.
"""

import casadi as ca
import numpy as np


def vech(S):
    """Lower triangle of the square matrix S, column by column: a column of n(n+1)/2 entries."""
    n = S.shape[0]
    return ca.vertcat(*[S[j:, j] for j in range(n)])


def lower(v, n):
    """The lower-triangular n×n matrix whose lower triangle (column by column) is v."""
    cols, start = [], 0
    for j in range(n):
        cols.append(ca.vertcat(ca.DM.zeros(j, 1), v[start:start + n - j]))
        start += n - j
    return ca.horzcat(*cols)


def unvech(v, n):
    """The symmetric n×n matrix whose lower triangle (column by column) is v."""
    L = lower(v, n)
    return L + L.T - ca.diag(ca.diag(L))


def lower_factor(P):
    """A lower-triangular L with L Lᵀ = P, for a symmetric positive semidefinite NumPy array P (n, n)
    — a Cholesky factor that exists for a singular P too: the QR factorisation of (V √Λ)ᵀ, P = V Λ Vᵀ,
    with the signs chosen so that diag L ≥ 0. Eigenvalues below zero (round-off) count as zero."""
    lam, V = np.linalg.eigh(np.asarray(P, float))
    _, R = np.linalg.qr((V * np.sqrt(np.clip(lam, 0.0, None))).T)
    L = R.T
    return L * np.where(np.diag(L) < 0, -1.0, 1.0)[None, :]


def joint_moments(L, M, Sigma):
    """(P, D) of the joint covariance held by its factors: P = L Lᵀ + M Mᵀ and D = M Σ½ᵀ, with L
    lower triangular (nx, nx), M (nx, p) and Σ½ the lower factor of Σ (p, p, a constant). Then
    S = [[P, D], [Dᵀ, Σ]] = F Fᵀ with F = [[L, M], [0, Σ½]]: positive semidefinite for any L and M,
    so that no variance of a quantity affine in (x, ξ) is negative, feasible or not. M Mᵀ is the part
    of P that ξ explains (D Σ⁻¹ Dᵀ) and L Lᵀ the covariance of x given ξ; M is in units of x's sd
    whatever the size of Σ, so it stays O(√P) as α → 0 or 1 (a factor of D Σ⁻¹ would grow as 1/Σ)."""
    root = ca.DM(lower_factor(np.array(ca.DM(Sigma))))
    return L @ L.T + M @ M.T, M @ root.T


def joint_factors(P, D, Sigma):
    """(L (nx, nx), M (nx, p)): the factors of `joint_moments` for NumPy arrays P (nx, nx), D (nx, p)
    and Σ (p, p): M = D Σ½⁻ᵀ (a pseudo-inverse) and L a lower-triangular factor of P − M Mᵀ
    (`lower_factor`; where round-off or an infeasible start leaves that indefinite, its negative
    eigenvalues count as 0)."""
    P, D, Sigma = (np.asarray(a, float) for a in (P, D, Sigma))
    M = D @ np.linalg.pinv(lower_factor(Sigma).T) if D.size else D
    return lower_factor(P - M @ M.T), M


def augmented_covariance(P, D, Sigma):
    """S = [[P, D], [Dᵀ, Σ]]: covariance of (x, ξ)."""
    return ca.vertcat(ca.horzcat(P, D), ca.horzcat(D.T, Sigma))


def augmented_jacobian(A, C):
    """Ā = [[A, C], [0, 0]]: drift Jacobian of (x, ξ), ξ constant."""
    n, p = C.shape
    return ca.vertcat(ca.horzcat(A, C), ca.DM.zeros(p, n + p))


def augmented_diffusion(G, p):
    """Ḡ = [G; 0]: diffusion of (x, ξ)."""
    return ca.vertcat(G, ca.DM.zeros(p, G.shape[1]))


def moment_rates(P, D, A, C, G, Sigma):
    """(P', D') of Eq. 3 at one instant."""
    P_dot = A @ P + P @ A.T + G @ G.T + C @ D.T + D @ C.T
    D_dot = A @ D + C @ Sigma
    return P_dot, D_dot


def mean_defect(m0, m1, f0, f1, h):
    """Trapezoidal collocation of m' = f: m₁ − m₀ − h/2 (f₀ + f₁)."""
    return m1 - m0 - h / 2 * (f0 + f1)


def covariance_defect(P0, D0, A0, C0, G0, P1, D1, A1, C1, G1, Sigma, h):
    """Gillis–Diehl trapezoidal defect of Eq. 3 over one interval of length h.

    Returns (defect of the P block, defect of the D block); both vanish on a feasible point.
    """
    n, p = D0.shape
    I = ca.DM.eye(n + p)
    S0, S1 = augmented_covariance(P0, D0, Sigma), augmented_covariance(P1, D1, Sigma)
    Ab0, Ab1 = augmented_jacobian(A0, C0), augmented_jacobian(A1, C1)
    Gb0, Gb1 = augmented_diffusion(G0, p), augmented_diffusion(G1, p)
    E1 = I - h / 2 * Ab1
    F0 = I + h / 2 * Ab0
    residual = E1 @ S1 @ E1.T - F0 @ S0 @ F0.T - h / 2 * (Gb0 @ Gb0.T + Gb1 @ Gb1.T)
    return residual[:n, :n], residual[:n, n:]


def covariance_step(P0, D0, A0, C0, G0, A1, C1, G1, Sigma, h):
    """(P₁, D₁): the moments at the end of an interval of length h that make `covariance_defect`
    vanish, given those at its start — the Gillis–Diehl equation solved for S₁,

        S₁ = E₁⁻¹ (F₀ S₀ F₀ᵀ + h/2 (Ḡ₀Ḡ₀ᵀ + Ḡ₁Ḡ₁ᵀ)) E₁⁻ᵀ,   E₁ = I − h/2 Ā₁,   F₀ = I + h/2 Ā₀,

    a congruence of a positive semidefinite matrix (module docstring), so P₁ is a covariance for any
    A. The ξξ block of S₁ is Σ again (Ā's last rows are 0). O((n + p)³); P₁ symmetrised against
    round-off. For CasADi MX (or DM) matrices."""
    n, p = D0.shape
    I = ca.DM.eye(n + p)
    Ab0, Ab1 = augmented_jacobian(A0, C0), augmented_jacobian(A1, C1)
    Gb0, Gb1 = augmented_diffusion(G0, p), augmented_diffusion(G1, p)
    F0, E1 = I + h / 2 * Ab0, I - h / 2 * Ab1
    right = F0 @ augmented_covariance(P0, D0, Sigma) @ F0.T + h / 2 * (Gb0 @ Gb0.T + Gb1 @ Gb1.T)
    S1 = ca.solve(E1, ca.solve(E1, right).T).T  # E₁⁻¹ (…) E₁⁻ᵀ
    return (S1[:n, :n] + S1[:n, :n].T) / 2, S1[:n, n:]


def joint_variance(Cx, Cxi, P, D, Sigma):
    """The covariance of q ≈ q̄ + Cx (x − m) + Cξ (ξ − μ) over (x, ξ): [Cx Cξ] S [Cx Cξ]ᵀ, S the
    augmented covariance [[P, D], [Dᵀ, Σ]]."""
    return Cx @ P @ Cx.T + Cx @ D @ Cxi.T + Cxi @ D.T @ Cx.T + Cxi @ Sigma @ Cxi.T


def closed_loop(A, B, C, G, S, Es, K, Ls):
    """(Ā, C̄, Ḡ): the linearisation of x' = f(x, u_ff + K (s(x) − s(m) + w_s), ξ) + G ẇ about the mean,
    with s ≈ s(m) + S (x − m) + Es (ξ − μ) and w_s white noise of intensity Σ_s = Ls Lsᵀ
    (Van Wouwe et al. 2022, S1 text Eq. 3 and 7-9, with ξ kept beside the noise):

        Ā = A + B K S,   C̄ = C + B K Es,   Ḡ = [G, B K Ls].

    Eq. 3 with these in place of A, C, G propagates the closed loop's P and D."""
    BK = B @ K
    return A + BK @ S, C + BK @ Es, ca.horzcat(G, BK @ Ls)


def feedback_effort(R, K, Vs, Sigma_s):
    """tr(R K (Vs + Σ_s) Kᵀ): the expected effort of the feedback part K (s − s(m) + w_s) of the
    command, Vs the sensed signals' covariance (S1 text Eq. 27 and 37, with a weight R). Σ_s enters
    as a covariance, as in Eq. 27; a white noise's own variance is unbounded."""
    return ca.trace(R @ K @ (Vs + Sigma_s) @ K.T)


def expected_quadratic(m, P, W, r):
    """E[(x − r)ᵀ W (x − r)] for x with mean m and covariance P: (m − r)ᵀ W (m − r) + tr(W P) (Eq. 7)."""
    e = m - r
    return e.T @ W @ e + ca.trace(W @ P)


def conditional_means(m, D, Sigma, mu, xi):
    """E[x(t) | ξ = ξ_j] ≈ m + D Σ⁺ (ξ_j − μ) on a solved trajectory: array (s, K, nx).

    m (K, nx), D (K, nx, p) and Σ (p, p), μ (p,) are NumPy arrays; xi (s, p) holds the values ξ_j.
    This is the best prediction of x affine in ξ given the first two moments of (x, ξ); for a ξ
    with two values (Bernoulli) any function of ξ is affine in it, so it recovers the two systems
    exactly from the moments of the exact ensemble: x₁ = m + D/α, x₀ = m − D/(1 − α). Σ⁺ is the
    pseudo-inverse, so a ξ without variance (α ∈ {0, 1}) gives x_j = m.
    """
    gain = np.einsum("kip,pq->kiq", np.asarray(D, float), np.linalg.pinv(np.atleast_2d(Sigma)))
    return np.asarray(m, float)[None] + np.einsum("kiq,jq->jki", gain, np.asarray(xi, float) - np.asarray(mu, float))


def conditional_covariance(P, D, Sigma):
    """Cov[x(t) | ξ] ≈ P − D Σ⁺ Dᵀ on a solved trajectory: array (K, nx, nx), the part of P that ξ
    does not explain (`conditional_means`), its negative eigenvalues (round-off) set to 0. P (K, nx,
    nx), D (K, nx, p) and Σ (p, p) are NumPy arrays."""
    D = np.asarray(D, float)
    C = np.asarray(P, float) - np.einsum("kip,pq,kjq->kij", D, np.linalg.pinv(np.atleast_2d(Sigma)), D)
    lam, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, 1, 2)))
    return np.einsum("kij,kj,klj->kil", V, np.clip(lam, 0.0, None), V)


def mixture_moments(w, xi, mu, M, P):
    """(m (K, nx), P (K, nx, nx), D (K, nx, p)): the moments of x and (x, ξ) over a mixture of copies
    j of weight w_j (s,), ξ = ξ_j (s, p), mean M_j (s, K, nx) and covariance P_j (s, K, nx, nx)
    (Remark after Problem 3, with noise: the law of total variance),

        m = Σ w_j m_j,   P = Σ w_j (P_j + (m_j − m)(m_j − m)ᵀ),   D = Σ w_j (m_j − m)(ξ_j − μ)ᵀ.

    NumPy arrays; μ (p,) is ξ's mean."""
    w, M = np.asarray(w, float), np.asarray(M, float)
    m = np.einsum("j,jki->ki", w, M)
    dev = M - m
    P = np.einsum("j,jkil->kil", w, np.asarray(P, float)) + np.einsum("j,jki,jkl->kil", w, dev, dev)
    D = np.einsum("j,jki,jl->kil", w, dev, np.asarray(xi, float) - np.asarray(mu, float))
    return m, P, D
