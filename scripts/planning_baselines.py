"""The problem ``bench_planning`` sets and the baselines it measures our planners
against: the random sparse models (``random_counts``), a dense-tensor value
iteration, the thesis's loop-per-state value iteration (figure 3), pymdptoolbox's
ValueIteration in a memory-limited child process, and tabular Q-learning.

Run as a script with a model file, this is that child process:
python scripts/planning_baselines.py MODEL.npz
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from brain.learning.q_learning import QLearner
from brain.learning.transitions import TransitionCounts

N_ACTIONS = 4
SUCCESSORS = 5
GOAL = 0
GOAL_VALUE = 100.0
DISCOUNT = 0.9
THRESHOLD = 1e-3  # delta [value units]
Q_SAMPLES_PER_PAIR = 5  # logged steps per state-action pair the Q-learner replays
Q_EPOCHS = 100  # replays of the sampled steps
Q_LEARNING_RATE = 0.1


def random_counts(n_states: int, seed: int) -> TransitionCounts:
    """~5 next states per pair (duplicates merge), each seen 1..5 times."""
    rng = np.random.default_rng(seed)
    counts = TransitionCounts(n_states, [f"action{i}" for i in range(N_ACTIONS)])
    pairs = n_states * N_ACTIONS * SUCCESSORS
    states = np.repeat(np.arange(n_states), N_ACTIONS * SUCCESSORS)
    actions = np.tile(np.repeat(np.arange(N_ACTIONS), SUCCESSORS), n_states)
    counts.add_many(states, actions, rng.integers(0, n_states, pairs),
                    counts=rng.integers(1, 6, pairs).astype(float))
    return counts



def dense_value_iteration(T_dense: np.ndarray, max_iterations: int) -> tuple[np.ndarray, int]:
    """The textbook dense version: Q = gamma T V over an (A, S, S) tensor."""
    n_states = T_dense.shape[1]
    values = np.zeros(n_states)
    values[GOAL] = GOAL_VALUE
    for iteration in range(1, max_iterations + 1):
        new_values = (DISCOUNT * np.einsum("asj,j->as", T_dense, values)).max(axis=0)
        new_values[GOAL] = GOAL_VALUE
        change = np.abs(new_values - values).max()
        values = new_values
        if change < THRESHOLD:
            break
    return values, iteration


def loop_value_iteration(rows: list[list[tuple[int, float]]], n_states: int,
                         max_iterations: int) -> tuple[list[float], int]:
    """Thesis figure 3 as written: for every state, for every action, sum over j."""
    values = [0.0] * n_states
    values[GOAL] = GOAL_VALUE
    for iteration in range(1, max_iterations + 1):
        new_values = []
        for i in range(n_states):
            if i == GOAL:
                new_values.append(GOAL_VALUE)
                continue
            best = 0.0
            for a in range(N_ACTIONS):
                q = DISCOUNT * sum(p * values[j] for j, p in rows[a * n_states + i])
                best = max(best, q)
            new_values.append(best)
        change = max(abs(x - y) for x, y in zip(new_values, values))
        values = new_values
        if change < THRESHOLD:
            break
    return values, iteration


def run_mdptoolbox(T: sp.csr_matrix, n_states: int, memory_mb: int, timeout_s: float,
                   reference: np.ndarray) -> dict:
    """pymdptoolbox's ValueIteration in a child process limited to ``memory_mb``."""
    with tempfile.TemporaryDirectory() as folder:
        model_file = Path(folder) / "model.npz"
        np.savez(model_file, data=T.data, indices=T.indices, indptr=T.indptr,
                 shape=np.array(T.shape))
        limit = memory_mb * 1024 * 1024

        def limit_memory() -> None:
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

        try:
            done = subprocess.run(
                [sys.executable, __file__, str(model_file)],
                capture_output=True, text=True, timeout=timeout_s, preexec_fn=limit_memory)
        except subprocess.TimeoutExpired:
            return {"status": f"timed out after {timeout_s:.0f} s"}
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        if "MemoryError" in done.stderr or "Unable to allocate" in done.stderr:
            return {"status": f"out of memory (limit {memory_mb} MB)"}
        if "No module named 'mdptoolbox'" in done.stderr:
            return {"status": "not installed (pip install pymdptoolbox)"}
        return {"status": f"failed: {tail}"}
    result = json.loads(lines[-1])
    values = np.array(result.pop("values"))
    result["status"] = "ok"
    result["max_abs_difference_to_ours"] = float(np.abs(values - reference).max())
    return result


def mdptoolbox_worker(model_file: str) -> None:
    """Child side: load the model, encode the goal as an absorbing self-loop whose
    reward keeps it at the goal value, and time pymdptoolbox's ValueIteration."""
    import mdptoolbox.mdp

    arrays = np.load(model_file)
    T = sp.csr_matrix((arrays["data"], arrays["indices"], arrays["indptr"]),
                      shape=tuple(arrays["shape"]))
    n_states = T.shape[1]
    transitions, rewards = [], np.zeros((n_states, N_ACTIONS))
    for a in range(N_ACTIONS):
        T_a = sp.lil_matrix(T[a * n_states:(a + 1) * n_states])
        T_a.rows[GOAL], T_a.data[GOAL] = [GOAL], [1.0]
        transitions.append(sp.csr_matrix(T_a))
    rewards[GOAL, :] = GOAL_VALUE * (1 - DISCOUNT)
    # pymdptoolbox stops on span(V' - V) < epsilon (1 - gamma) / gamma: match delta.
    epsilon = THRESHOLD * DISCOUNT / (1 - DISCOUNT)
    start = time.perf_counter()
    solver = mdptoolbox.mdp.ValueIteration(transitions, rewards, DISCOUNT, epsilon=epsilon,
                                           max_iter=10_000, initial_value=0)
    setup_s = time.perf_counter() - start
    solver.V = np.zeros(n_states)
    solver.V[GOAL] = GOAL_VALUE
    start = time.perf_counter()
    solver.run()
    run_s = time.perf_counter() - start
    print(json.dumps({"setup_ms": setup_s * 1e3, "run_ms": run_s * 1e3,
                      "iterations": int(solver.iter), "values": list(solver.V)}))


def q_learning_baseline(T: sp.csr_matrix, n_states: int, plan, seed: int) -> dict:
    """Q-learning on ``Q_SAMPLES_PER_PAIR`` steps per pair drawn from the model's own
    probabilities, replayed ``Q_EPOCHS`` times in shuffled order."""
    rng = np.random.default_rng(seed + 2)
    states, actions, next_states = [], [], []
    for row in range(T.shape[0]):
        begin, end = T.indptr[row], T.indptr[row + 1]
        if begin == end:
            continue
        drawn = rng.choice(T.indices[begin:end], size=Q_SAMPLES_PER_PAIR, p=T.data[begin:end])
        states += [row % n_states] * Q_SAMPLES_PER_PAIR
        actions += [row // n_states] * Q_SAMPLES_PER_PAIR
        next_states += drawn.tolist()
    rewards = np.zeros(len(states))
    learner = QLearner(n_states, N_ACTIONS, goal_states=[GOAL], goal_value=GOAL_VALUE,
                       learning_rate=Q_LEARNING_RATE, discount=DISCOUNT)
    start = time.perf_counter()
    largest = learner.train_logged(states, actions, rewards, next_states, Q_EPOCHS, rng)
    seconds = time.perf_counter() - start
    return {"ms": seconds * 1e3, "epochs": Q_EPOCHS, "steps": len(states),
            "last_epoch_max_td_error": largest,
            "max_abs_difference_to_vi": float(np.abs(learner.values - plan.values).max()),
            "policy_agreement": float(np.mean(np.argmax(learner.q, axis=1) == plan.policy))}




if __name__ == "__main__":
    mdptoolbox_worker(sys.argv[1])
