"""Benchmark: neural gas and K-means against scikit-learn's KMeans on Gaussian mixtures.

Two mixtures of 300 components in 168 dimensions (the thesis' cluster count and
PHOG length), seeded, with known component means:

* ``places``: component means are a smooth random function of a pose (75 floor
  positions x 4 headings), as PHOG vectors of nearby poses are similar; the
  structure neural gas is meant for;
* ``isotropic``: 300 independent random means, all about equally far apart; the
  hard case for a rank-based method started at lambda = k / 2.

Figures, per data set and size:

* time of one neural gas epoch as a ratio to one float32 BLAS squared-distance
  computation of the same size (N x k x D, ``kmeans.squared_distances``), at
  lambda = k/2 (all ranks weighted), k/10, 2 and 0.01 (winner only), and the mean
  over the 30-epoch schedule (target <= 3);
* total time and final quantization error (mean squared distance of a point to
  its nearest centre, float64) of neural gas with its defaults (the thesis' start:
  data-point seeds, lambda k/2 -> 0.01, 30 epochs; then the dead-unit fix, useless-
  unit swaps, batch K-means and online refinement), the same annealing with the
  old finish (batch K-means only), neural gas from k-means++ seeds (lambda 2 ->
  0.01, 20 epochs), our fit_kmeans (data-point seeds and k-means++), next to
  scikit-learn's KMeans (k-means++, n_init=1) measured in the same run;
* the default neural gas and KMeans again for ``--seeds`` seeds (default 3), as
  error differences of about 1 % are seed noise: mean and spread (max - min).

Targets, printed as a table at the end: (a) mean epoch <= 3 distance
computations, (b) neural gas' mean time <= 2x KMeans' mean time, (c) neural gas'
mean error <= KMeans' mean error.

BLAS and OpenMP run with ``--threads`` threads (default 1: the machine is shared),
set through the environment before numpy loads.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 50_000], help="numbers of vectors")
    parser.add_argument("--data", nargs="+", default=["places", "isotropic"], choices=["places", "isotropic"])
    parser.add_argument("--clusters", type=int, default=300)
    parser.add_argument("--dims", type=int, default=168)
    parser.add_argument("--seed", type=int, default=0, help="seed of the data and of the first fits")
    parser.add_argument("--seeds", type=int, default=3, help="fit seeds for the error and time targets")
    parser.add_argument("--threads", type=int, default=1, help="BLAS / OpenMP threads")
    parser.add_argument("--json", default="bench_clustering.json", help="where to write the figures")
    return parser.parse_args()


ARGS = parse_args() if __name__ == "__main__" else None
if ARGS is not None:
    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[variable] = str(ARGS.threads)

import numpy as np  # noqa: E402  (after the thread settings)

from brain.learning.kmeans import fit_kmeans, quantization_error, squared_distances  # noqa: E402
from brain.learning.neural_gas import fit_neural_gas, lambda_schedule, neural_gas_epoch  # noqa: E402

THESIS_EPOCHS = 30
NEURAL_GAS = "neural gas (defaults: points, lambda k/2, 30 ep)"
SKLEARN = "scikit-learn KMeans (k-means++, n_init=1)"
SEEDED_EPOCHS = 20
SEEDED_LAMBDA_START = 2.0


def places_mixture(n: int, k: int, dims: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    headings = 4
    positions = rng.random((k // headings, 2))
    theta = np.repeat(np.arange(headings) * 2 * np.pi / headings, k // headings)
    pose = np.column_stack([np.tile(positions, (headings, 1)), np.cos(theta), np.sin(theta)])
    features = 64
    frequencies = rng.standard_normal((4, features)) * np.array([4.0, 4.0, 1.5, 1.5])[:, None]
    phases = rng.random(features) * 2 * np.pi
    mixing = rng.standard_normal((features, dims)) / np.sqrt(features)
    means = (np.cos(pose @ frequencies + phases) @ mixing).astype(np.float32)
    labels = rng.integers(means.shape[0], size=n)
    X = means[labels] + np.float32(0.1) * rng.standard_normal((n, dims), dtype=np.float32)
    return X.astype(np.float32), means, labels


def isotropic_mixture(n: int, k: int, dims: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    means = rng.standard_normal((k, dims)).astype(np.float32)
    labels = rng.integers(k, size=n)
    X = means[labels] + np.float32(0.5) * rng.standard_normal((n, dims), dtype=np.float32)
    return X.astype(np.float32), means, labels


def best_time(action, repeats: int) -> float:
    action()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


def timed(action):
    start = time.perf_counter()
    result = action()
    return result, time.perf_counter() - start


def paired_ratio(action, baseline, repeats: int) -> float:
    """Median over ``repeats`` of time(action) / time(baseline), each pair measured
    back to back so that load from other processes hits both alike."""
    action()
    baseline()
    ratios = []
    for _ in range(repeats):
        base_s = timed(baseline)[1]
        ratios.append(timed(action)[1] / base_s)
    return float(np.median(ratios))


def epoch_ratios(X: np.ndarray, k: int, rng: np.random.Generator) -> dict:
    centres = X[rng.choice(X.shape[0], k, replace=False)]
    repeats = 7 if X.shape[0] <= 20_000 else 3

    def distances():
        return squared_distances(X, centres)

    figures = {
        "distance_s": best_time(distances, repeats),
        "gemm_only_s": best_time(lambda: X @ centres.T, repeats),
    }
    for name, lambda_ in (("k/2", k / 2), ("k/10", k / 10), ("2", 2.0), ("0.01", 0.01)):
        figures[f"epoch_ratio_lambda_{name}"] = paired_ratio(lambda: neural_gas_epoch(X, centres, lambda_), distances, repeats)
    schedule = lambda_schedule(k / 2, 0.01, THESIS_EPOCHS)
    sampled = [paired_ratio(lambda: neural_gas_epoch(X, centres, float(lam)), distances, 1) for lam in schedule[::2]]
    figures["epoch_ratio_schedule_mean"] = float(np.mean(sampled))
    figures["epoch_ratio_schedule_max"] = float(np.max(sampled))
    return figures


def run_case(data: str, n: int, args: argparse.Namespace) -> dict:
    rng = np.random.default_rng(args.seed)
    make = places_mixture if data == "places" else isotropic_mixture
    X, means, labels = make(n, args.clusters, args.dims, rng)
    k = args.clusters
    case = {"data": data, "n": n, "k": k, "dims": args.dims, "true_means_error": quantization_error(X, means, labels)}
    case.update(epoch_ratios(X, k, rng))
    runs = {
        NEURAL_GAS: lambda: fit_neural_gas(X, k, args.seed),
        "  same annealing, old finish (Lloyd only)": lambda: fit_neural_gas(
            X, k, args.seed, epochs=THESIS_EPOCHS, dead_unit_rounds=0, swap_rounds=0, online_epochs=0
        ),
        "neural gas (k-means++ seeds, lambda 2, 20 ep)": lambda: fit_neural_gas(
            X, k, args.seed, epochs=SEEDED_EPOCHS, lambda_start=SEEDED_LAMBDA_START, init="k-means++"
        ),
        "fit_kmeans (points)": lambda: fit_kmeans(X, k, args.seed),
        "fit_kmeans (k-means++)": lambda: fit_kmeans(X, k, args.seed, init="k-means++"),
    }
    results = {}
    for name, action in runs.items():
        fitted, seconds = timed(action)
        results[name] = {"seconds": seconds, "error": quantization_error(X, fitted.centres)}
    try:
        from sklearn.cluster import KMeans
    except ImportError:
        print("scikit-learn is not installed: skipping the KMeans baseline (pip install scikit-learn)")
        KMeans = None
    else:
        fitted, seconds = timed(lambda: KMeans(n_clusters=k, n_init=1, random_state=args.seed).fit(X))
        results[SKLEARN] = {
            "seconds": seconds,
            "error": quantization_error(X, fitted.cluster_centers_.astype(np.float32)),
        }
    baseline = results.get(SKLEARN)
    for figures in results.values():
        if baseline is not None:
            figures["time_vs_sklearn"] = figures["seconds"] / baseline["seconds"]
            figures["error_vs_sklearn"] = figures["error"] / baseline["error"]
    case["runs"] = results
    if KMeans is not None:
        case["seeds"] = seed_comparison(X, k, args, KMeans, results)
    return case


def seed_comparison(X: np.ndarray, k: int, args: argparse.Namespace, KMeans, first: dict) -> dict:
    """Default neural gas and KMeans for ``args.seeds`` fit seeds (the first one
    taken from ``first``): per-seed figures, means and spreads."""
    figures = {}
    for name, fit in ((NEURAL_GAS, lambda seed: fit_neural_gas(X, k, seed).centres),
                      (SKLEARN, lambda seed: KMeans(n_clusters=k, n_init=1, random_state=seed).fit(X)
                       .cluster_centers_.astype(np.float32))):
        seconds, errors = [first[name]["seconds"]], [first[name]["error"]]
        for seed in range(args.seed + 1, args.seed + args.seeds):
            centres, took = timed(lambda: fit(seed))
            seconds.append(took)
            errors.append(quantization_error(X, centres))
        figures[name] = {"seconds": seconds, "errors": errors, "mean_seconds": float(np.mean(seconds)),
                         "mean_error": float(np.mean(errors)), "error_spread": float(np.ptp(errors))}
    gas, base = figures[NEURAL_GAS], figures[SKLEARN]
    figures["time_vs_sklearn"] = gas["mean_seconds"] / base["mean_seconds"]
    figures["error_vs_sklearn"] = gas["mean_error"] / base["mean_error"]
    figures["per_seed_error_vs_sklearn"] = [a / b for a, b in zip(gas["errors"], base["errors"])]
    return figures


def targets(case: dict) -> list[tuple[str, float, float, bool]]:
    """(target, measured, limit, met) for one case."""
    rows = [("(a) mean epoch / distance computation", case["epoch_ratio_schedule_mean"], 3.0)]
    if "seeds" in case:
        rows.append(("(b) neural gas time / KMeans time", case["seeds"]["time_vs_sklearn"], 2.0))
        rows.append(("(c) neural gas error / KMeans error", case["seeds"]["error_vs_sklearn"], 1.0))
    return [(name, value, limit, bool(value <= limit)) for name, value, limit in rows]


def print_targets(cases: list[dict]) -> None:
    print("\n== targets (neural gas with its defaults; (b), (c) over the fit seeds' means)")
    print(f"{'case':22s} {'target':40s} {'measured':>9s} {'limit':>6s}  result")
    for case in cases:
        for name, value, limit, met in case["targets"]:
            print(f"{case['data'] + ' N=' + str(case['n']):22s} {name:40s} {value:9.4f} {limit:6.2f}  "
                  f"{'met' if met else 'NOT MET'}")


def print_case(case: dict) -> None:
    print(f"\n== {case['data']} mixture, N={case['n']}, k={case['k']}, D={case['dims']} "
          f"(error of the true means: {case['true_means_error']:.5f})")
    print(f"one distance computation {case['distance_s'] * 1e3:.1f} ms (GEMM alone {case['gemm_only_s'] * 1e3:.1f} ms)")
    ratios = [key for key in case if key.startswith("epoch_ratio")]
    print("neural gas epoch / distance computation: " + ", ".join(f"{key[12:]} {case[key]:.2f}" for key in ratios))
    print(f"{'method':48s} {'time [s]':>9s} {'x sklearn':>9s} {'error':>10s} {'x sklearn':>9s}")
    for name, figures in case["runs"].items():
        print(f"{name:48s} {figures['seconds']:9.2f} {figures.get('time_vs_sklearn', float('nan')):9.2f} "
              f"{figures['error']:10.5f} {figures.get('error_vs_sklearn', float('nan')):9.4f}")
    if "seeds" in case:
        seeds = case["seeds"]
        print(f"over {len(seeds[SKLEARN]['errors'])} fit seeds (mean, spread = max - min):")
        for name in (NEURAL_GAS, SKLEARN):
            f = seeds[name]
            print(f"  {name:46s} time {f['mean_seconds']:6.2f} s  error {f['mean_error']:.5f} "
                  f"(spread {f['error_spread']:.5f})")
        print(f"  neural gas / KMeans: time {seeds['time_vs_sklearn']:.3f}, error {seeds['error_vs_sklearn']:.4f} "
              f"(per seed {', '.join(f'{r:.4f}' for r in seeds['per_seed_error_vs_sklearn'])})")


def main(args: argparse.Namespace) -> int:
    report = {"blas_threads": args.threads, "numpy": np.__version__, "cases": []}
    print(f"BLAS/OpenMP threads: {args.threads}; numpy {np.__version__}")
    for data in args.data:
        for n in args.sizes:
            case = run_case(data, n, args)
            case["targets"] = [
                {"target": name, "measured": value, "limit": limit, "met": met}
                for name, value, limit, met in targets(case)
            ]
            print_case(case)
            report["cases"].append(case)
    print_targets([{**case, "targets": [tuple(t.values()) for t in case["targets"]]} for case in report["cases"]])
    report["all_targets_met"] = all(t["met"] for case in report["cases"] for t in case["targets"])
    with open(args.json, "w", encoding="utf-8") as out:
        json.dump(report, out, indent=2)
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main(ARGS))
