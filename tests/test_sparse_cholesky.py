import numpy as np
import scipy.sparse as sp

from brain.learning.sparse_cholesky import SpdSolver


def _grid_laplacian(side: int, weights: np.ndarray) -> sp.csc_matrix:
    """A pose graph's shape: a side x side grid of unknowns, neighbours coupled
    by these edge weights, plus a diagonal that makes it positive definite."""
    n = side * side
    index = np.arange(n).reshape(side, side)
    a = np.concatenate([index[:, :-1].ravel(), index[:-1, :].ravel()])
    b = np.concatenate([index[:, 1:].ravel(), index[1:, :].ravel()])
    w = weights[:len(a)]
    off = sp.coo_matrix((-w, (a, b)), shape=(n, n))
    off = off + off.T
    degree = -np.asarray(off.sum(axis=1)).ravel()
    return (off + sp.diags(degree + 0.1)).tocsc()


def test_solves_match_a_dense_solve_as_the_numbers_change_on_one_pattern():
    rng = np.random.default_rng(0)
    solver = SpdSolver()
    for _ in range(3):  # the Gauss-Newton use: one pattern, new weights every step
        H = _grid_laplacian(12, rng.uniform(0.5, 2.0, 400))
        rhs = rng.normal(size=H.shape[0])
        np.testing.assert_allclose(solver.solve(H, rhs), np.linalg.solve(H.toarray(), rhs), rtol=1e-9, atol=1e-9)


def test_a_new_pattern_gets_its_own_order():
    rng = np.random.default_rng(1)
    solver = SpdSolver()
    small = _grid_laplacian(5, rng.uniform(0.5, 2.0, 100))
    solver.solve(small, np.ones(25))
    larger = _grid_laplacian(9, rng.uniform(0.5, 2.0, 200))
    rhs = rng.normal(size=81)
    np.testing.assert_allclose(solver.solve(larger, rhs), np.linalg.solve(larger.toarray(), rhs), atol=1e-9)
    # same size, one coupling fewer: the pattern differs though the shape does not
    pruned = larger.tolil()
    pruned[0, 1] = pruned[1, 0] = 0.0
    pruned = pruned.tocsc()
    pruned.eliminate_zeros()
    np.testing.assert_allclose(solver.solve(pruned, rhs), np.linalg.solve(pruned.toarray(), rhs), atol=1e-9)


def test_a_matrix_short_of_positive_definite_is_still_solved():
    H = sp.csc_matrix(np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 3.0]]))  # eigenvalues 3, -1, 3
    rhs = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(SpdSolver().solve(H, rhs), np.linalg.solve(H.toarray(), rhs), atol=1e-12)
