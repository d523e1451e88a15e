"""Benchmark the planners on random sparse navigation-like models.

For S = 300, 3,000, 30,000 and 300,000 states x 4 actions, each state-action pair
leading to ~5 random next states (seeded), with one absorbing goal worth 100 and no
step rewards, this measures in one run:

* our value iteration to convergence (threshold delta) and its floor: the same
  number of plain sparse matrix-vector products T @ v;
* a dense-tensor value iteration and the thesis's loop-per-state value iteration
  (figure 3, pure Python), where they fit in memory and time;
* pymdptoolbox's ValueIteration, in a subprocess with a memory limit, reported as
  "out of memory" instead of taking the bench down;
* a prioritized-sweeping update after one changed count (Moore & Atkeson, U_max,
  lambda; with exact "small backup" priorities and with figure 4's bound), next to
  a full replan of the changed model (best of 3), and its error against the exact
  values. The speedup divides the replan by the *mean* update, outliers included
  (each update's best of 3 replays of the same change sequence);
* the model-free baseline, tabular Q-learning (``QLearner``), replaying steps sampled
  from the same model for a fixed number of epochs, with its error and policy
  agreement against value iteration (pure Python, up to 300 states by default).

Run: python scripts/bench_planning.py [--sizes 300,3000] [--json bench_planning.json]
pymdptoolbox is a benchmark-only extra: pip install pymdptoolbox into the venv.
The models and the baselines are ``planning_baselines``'s, beside this script.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import scipy

from brain.learning.prioritized_sweeping import PrioritizedSweeper
from brain.learning.value_iteration import value_iteration
from planning_baselines import (DISCOUNT, GOAL, GOAL_VALUE, N_ACTIONS, SUCCESSORS, THRESHOLD, dense_value_iteration,
                                loop_value_iteration, q_learning_baseline, random_counts, run_mdptoolbox)

EXACT_THRESHOLD = 1e-8
DENSE_LIMIT_BYTES = 1.0e9
LOOP_LIMIT_STATES = 300


def best_time(function, repeats: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def sweeping_updates(n_states: int, seed: int, changes: int, min_priority: float,
                     max_updates: int, exact_priorities: bool) -> dict:
    """Apply ``changes`` single-count changes one by one; time each sweeper update and
    compare with a full replan of the changed model. The sweeper starts from values
    converged to a tenth of lambda, as the navigator's first plan of a goal does."""
    T_before = random_counts(n_states, seed).stacked_probabilities()
    before = value_iteration(T_before, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT,
                             0.1 * min_priority)
    # The same change sequence is replayed on fresh sweepers; each change keeps its
    # fastest run, so a time slice lost to another process does not count as work.
    runs = 3 if n_states <= 30_000 else 1
    seconds = np.full(changes, np.inf)
    build_s = np.inf
    for _ in range(runs):
        counts = random_counts(n_states, seed)
        start = time.perf_counter()
        sweeper = PrioritizedSweeper(T_before, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT,
                                     max_updates=max_updates, min_priority=min_priority,
                                     initial_values=before.values,
                                     exact_priorities=exact_priorities)
        build_s = min(build_s, time.perf_counter() - start)
        rng = np.random.default_rng(seed + 1)
        backups = []
        for k in range(changes):
            state, action = int(rng.integers(n_states)), int(rng.integers(N_ACTIONS))
            counts.add(state, action, int(rng.integers(n_states)))
            next_states, probabilities = counts.next_state_probabilities(state, action)
            start = time.perf_counter()
            backups.append(sweeper.update_transition(state, action, next_states, probabilities))
            seconds[k] = min(seconds[k], time.perf_counter() - start)
    T_after = counts.stacked_probabilities()
    repeats = 3 if n_states <= 30_000 else 1
    replan_s, replan = best_time(lambda: value_iteration(
        T_after, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT, THRESHOLD), repeats)
    warm_s, _ = best_time(lambda: value_iteration(
        T_after, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT, THRESHOLD,
        initial_values=before.values), repeats)
    exact = value_iteration(T_after, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT,
                            EXACT_THRESHOLD)
    ms = seconds * 1e3
    return {
        "priorities": "exact (small backups)" if exact_priorities else "figure 4 bound",
        "lambda": min_priority, "u_max": max_updates, "changes": changes, "runs": runs,
        "build_ms": build_s * 1e3,
        "update_ms_mean": float(ms.mean()), "update_ms_median": float(np.median(ms)),
        "update_ms_max": float(ms.max()),
        "backups_mean": float(np.mean(backups)), "backups_max": int(np.max(backups)),
        "full_replan_ms": replan_s * 1e3, "warm_replan_ms": warm_s * 1e3,
        "speedup_mean_vs_full_replan": replan_s * 1e3 / float(ms.mean()),
        "max_abs_error_sweeper": float(np.abs(sweeper.values - exact.values).max()),
        "max_abs_error_full_replan": float(np.abs(replan.values - exact.values).max()),
        "policy_agreement": float(np.mean(sweeper.result().policy == exact.policy)),
    }


def bench_size(n_states: int, args) -> dict:
    print(f"\n== {n_states:,} states x {N_ACTIONS} actions ==", flush=True)
    counts = random_counts(n_states, args.seed)
    T = counts.stacked_probabilities()
    repeats = max(1, min(50, int(3e6 // max(T.nnz, 1))))
    row = {"states": n_states, "actions": N_ACTIONS, "nonzeros": int(T.nnz), "repeats": repeats}

    ones = np.ones(n_states)
    plan = value_iteration(T, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT, THRESHOLD)

    def floor() -> None:
        for _ in range(plan.iterations):
            T @ ones

    # Interleaved, so that both see the same share of a machine shared with others.
    vi_s = floor_s = float("inf")
    for _ in range(repeats):
        vi_s = min(vi_s, best_time(lambda: value_iteration(
            T, None, N_ACTIONS, [GOAL], GOAL_VALUE, DISCOUNT, THRESHOLD), 1)[0])
        floor_s = min(floor_s, best_time(floor, 1)[0])
    row.update(vi_ms=vi_s * 1e3, vi_iterations=plan.iterations, floor_ms=floor_s * 1e3,
               vi_over_floor=vi_s / floor_s)
    print(f"value iteration {vi_s * 1e3:.3f} ms in {plan.iterations} sweeps; floor "
          f"{floor_s * 1e3:.3f} ms -> {vi_s / floor_s:.2f}x", flush=True)

    dense_bytes = N_ACTIONS * n_states * n_states * 8
    if dense_bytes <= DENSE_LIMIT_BYTES:
        T_dense = T.toarray().reshape(N_ACTIONS, n_states, n_states)
        dense_s, (dense_values, dense_iterations) = best_time(
            lambda: dense_value_iteration(T_dense, 10_000), 1 if n_states > 300 else 5)
        del T_dense
        row["dense"] = {"ms": dense_s * 1e3, "iterations": dense_iterations,
                        "max_abs_difference_to_ours":
                            float(np.abs(dense_values - plan.values).max())}
        print(f"dense tensor VI {dense_s * 1e3:.1f} ms", flush=True)
    else:
        row["dense"] = {"status": f"skipped: the dense tensor needs {dense_bytes / 1e9:.0f} GB"}
    if n_states <= LOOP_LIMIT_STATES:
        coo = T.tocoo()
        rows: list[list[tuple[int, float]]] = [[] for _ in range(T.shape[0])]
        for r, c, p in zip(coo.row.tolist(), coo.col.tolist(), coo.data.tolist()):
            rows[r].append((c, p))
        loop_s, (loop_values, loop_iterations) = best_time(
            lambda: loop_value_iteration(rows, n_states, 10_000), 1)
        row["loop"] = {"ms": loop_s * 1e3, "iterations": loop_iterations,
                       "max_abs_difference_to_ours":
                           float(np.abs(np.array(loop_values) - plan.values).max())}
        print(f"loop-per-state VI {loop_s * 1e3:.1f} ms", flush=True)
    else:
        row["loop"] = {"status": f"skipped above {LOOP_LIMIT_STATES} states (pure Python, "
                                 f"~{n_states / LOOP_LIMIT_STATES:.0f}x the 300-state time)"}

    if n_states <= args.q_learning_limit:
        row["q_learning"] = q_learning_baseline(T, n_states, plan, args.seed)
        q = row["q_learning"]
        print(f"Q-learning (model-free baseline) {q['ms']:.0f} ms, {q['epochs']} epochs of "
              f"{q['steps']:,} steps; error {q['max_abs_difference_to_vi']:.3f}, policy agreement "
              f"{q['policy_agreement']:.2f}", flush=True)
    else:
        row["q_learning"] = {"status": f"skipped above {args.q_learning_limit} states (pure Python)"}

    if args.skip_mdptoolbox:
        row["mdptoolbox"] = {"status": "skipped (--skip-mdptoolbox)"}
    else:
        row["mdptoolbox"] = run_mdptoolbox(T, n_states, args.mdptoolbox_memory_mb,
                                           args.mdptoolbox_timeout_s, plan.values)
    print(f"pymdptoolbox: {_mdptoolbox_text(row['mdptoolbox'])}", flush=True)

    row["sweeping"] = [sweeping_updates(n_states, args.seed, args.changes, lam, args.u_max, exact)
                       for lam in args.lambdas for exact in (True, False)]
    for sweep in row["sweeping"]:
        print(f"prioritized sweeping, {sweep['priorities']}, lambda={sweep['lambda']:g}: update mean "
              f"{sweep['update_ms_mean']:.3f} ms (median {sweep['update_ms_median']:.3f}, max "
              f"{sweep['update_ms_max']:.2f}), full replan {sweep['full_replan_ms']:.2f} ms -> "
              f"{sweep['speedup_mean_vs_full_replan']:.1f}x; error "
              f"{sweep['max_abs_error_sweeper']:.4f}", flush=True)
    return row


def _mdptoolbox_text(result: dict) -> str:
    if result.get("status") != "ok":
        return result["status"]
    return (f"{result['run_ms']:.2f} ms run + {result['setup_ms']:.1f} ms setup, "
            f"{result['iterations']} sweeps")


def print_table(rows: list[dict]) -> None:
    print("\nvalue iteration to convergence (delta 1e-3) [ms]")
    print(f"{'states':>8} | {'ours':>9} | {'sweeps':>6} | {'floor':>9} | {'ours/floor':>10} | "
          f"{'dense':>8} | {'loop':>8} | {'Q-learn':>8} | pymdptoolbox run")
    for row in rows:
        dense, loop, mdp = row["dense"].get("ms"), row["loop"].get("ms"), row["mdptoolbox"]
        q = row["q_learning"].get("ms")
        mdp_text = f"{mdp['run_ms']:.2f}" if mdp.get("status") == "ok" else mdp["status"]
        print(f"{row['states']:>8,} | {row['vi_ms']:9.3f} | {row['vi_iterations']:>6} | "
              f"{row['floor_ms']:9.3f} | {row['vi_over_floor']:9.2f}x | "
              f"{'-' if dense is None else f'{dense:.1f}':>8} | "
              f"{'-' if loop is None else f'{loop:.1f}':>8} | "
              f"{'-' if q is None else f'{q:.0f}':>8} | {mdp_text}")
    print("\nprioritized sweeping after one changed count [ms], against a full replan")
    print(f"{'states':>8} | {'priorities':<22} | {'lambda':>6} | {'mean':>8} | {'median':>8} | "
          f"{'max':>8} | {'backups':>7} | {'replan':>9} | {'speedup':>8} | {'error':>6}")
    for row in rows:
        for sweep in row["sweeping"]:
            print(f"{row['states']:>8,} | {sweep['priorities']:<22} | {sweep['lambda']:>6g} | "
                  f"{sweep['update_ms_mean']:8.3f} | {sweep['update_ms_median']:8.3f} | "
                  f"{sweep['update_ms_max']:8.2f} | {sweep['backups_mean']:7.1f} | "
                  f"{sweep['full_replan_ms']:9.2f} | {sweep['speedup_mean_vs_full_replan']:7.1f}x | "
                  f"{sweep['max_abs_error_sweeper']:6.4f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="300,3000,30000,300000",
                        help="comma-separated state counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--changes", type=int, default=50,
                        help="single-count changes timed per size and lambda")
    parser.add_argument("--lambdas", type=lambda s: [float(x) for x in s.split(",")],
                        default=[1e-3, 1e-2], help="prioritized sweeping accuracy lambda")
    parser.add_argument("--u-max", type=int, default=100_000,
                        help="prioritized sweeping U_max: backups per update")
    parser.add_argument("--mdptoolbox-memory-mb", type=int, default=2048)
    parser.add_argument("--mdptoolbox-timeout-s", type=float, default=60.0)
    parser.add_argument("--skip-mdptoolbox", action="store_true")
    parser.add_argument("--q-learning-limit", type=int, default=LOOP_LIMIT_STATES,
                        help="largest state count the Q-learning baseline runs on")
    parser.add_argument("--json", default="bench_planning.json")
    args = parser.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    rows = [bench_size(n, args) for n in sizes]
    print_table(rows)
    report = {
        "benchmark": "planning",
        "python": platform.python_version(), "numpy": np.__version__,
        "scipy": scipy.__version__, "machine": platform.machine(),
        "settings": {"actions": N_ACTIONS, "successors_per_pair": SUCCESSORS,
                     "discount": DISCOUNT, "threshold": THRESHOLD, "goal_value": GOAL_VALUE,
                     "seed": args.seed, "u_max": args.u_max, "lambdas": args.lambdas},
        "sizes": rows,
    }
    Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
