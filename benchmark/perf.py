"""`python -m benchmark.perf`: updates per second of the backends and gym env steps per second.

``python -m benchmark.perf --backend spring`` times one backend: one line per
repeat, the median, and as its last line ``updates_per_s=<median>``.

``python -m benchmark.perf --all [--baseline]`` times, side by side in one run,
the updates/s of every backend and the env steps/s of the gym environment
(:class:`benchmark.envs.gym_adapter.CuttingEnv`, seeded random discrete actions)
on each; ``--baseline`` adds ``mujoco-baseline``, the MuJoCo backend under
:data:`~benchmark.physics.mujoco_model.BASELINE_OPTIONS` (the settings before
the 2-step scheme: 4 steps of 4 ms, solver tolerance 1e-8). Each repeat runs every variant back to
back, so a loaded machine slows all of them alike; medians, best repeats and per-repeat ratios are reported.

``python -m benchmark.perf --training drl [--shape 11] [--repeats 5]`` times the
training loop: seconds per candidate training of a learned method at its
configured budget (baselines/hyperparams), one line per candidate (the first
also pays for imports, compilation and settling the training levels, so it is
left out of the median), and as its last line ``s_per_candidate=<median>``. The
Table 1 wall time is about (number of candidate trainings) x that / workers.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from benchmark.experiments.cli import add_sheet_args, check_at_least, exit_on_user_error, sheet_config_from_args
from baselines.registry import LEARNED_METHODS
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import unknown_choice
from benchmark.physics import BACKENDS, check_backend, make_backend

ENV_TASK = "cut_11_diagonal"


def _start_updates(backend) -> None:
    """A settled sheet with the scissors lowered in its centre, one update done (a first call may compile)."""
    cfg = backend.config
    backend.reset(0)
    backend.settle()
    centre = cfg.origin + 0.5 * cfg.span
    backend.set_scissors(centre, centre)
    backend.update()


def _time_updates(backend, updates: int) -> float:
    start = time.perf_counter()
    for _ in range(updates):
        backend.update()
    return time.perf_counter() - start


def measure_updates(backend, updates: int) -> float:
    """Updates per second of a settled sheet with the scissors lowered in its centre."""
    _start_updates(backend)
    return updates / _time_updates(backend, updates)


def _actions(env, steps: int, seed: int = 0) -> np.ndarray:
    """``steps`` seeded random actions of ``env``'s action space."""
    rng = np.random.default_rng(seed)
    return rng.integers(env.action_space.n, size=steps) if hasattr(env.action_space, "n") else \
        rng.uniform(-1.0, 1.0, (steps, 2))


def _time_env_steps(env, actions, seed: int = 0) -> float:
    """Seconds to take ``actions`` (seeded random ones), resets (a cached settle) included."""
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, _, _ = env.step(action)
        if terminated:
            env.reset(seed=seed)
    return time.perf_counter() - start


def _variant_backend(name: str, config):
    if name == "mujoco-baseline":
        from benchmark.physics.mujoco_backend import MujocoBackend  # MuJoCo only when asked
        from benchmark.physics.mujoco_model import BASELINE_OPTIONS

        return MujocoBackend(config, BASELINE_OPTIONS)
    return make_backend(name, config)


def _variant_env(name: str, config):
    from benchmark.envs import suite  # dm_control and gymnasium only for --all
    from benchmark.envs.gym_adapter import CuttingEnv

    cutting = suite.load(ENV_TASK, "spring", {"sheet": config}).task.cutting
    return CuttingEnv(suite.make_environment(cutting, _variant_backend(name, config)))


def measure_training(method: str, backend: str, config, shape: int, candidates: int) -> list[float]:
    """Seconds of each of the first ``candidates`` + 1 candidate trainings of ``method`` on built-in contour
    ``shape`` (test seed 0, training seed 0), as a Table 1 unit trains them (one job each)."""
    from benchmark.experiments import phases  # noqa: PLC0415 - torch only for --training
    from benchmark.experiments.cli import StudyArgs
    from benchmark.experiments.runner import UnitSpec
    from benchmark.tasks.episode import TaskConfig

    study = StudyArgs([method], BUILTIN_CONTOURS, [shape])
    spec = UnitSpec(backend, BUILTIN_CONTOURS[shape], method, 1, 0, config, TaskConfig(),
                    study.method_kwargs(method, 30), "")
    plan = phases.plan_job(spec)
    times = []
    for job in plan["jobs"][: candidates + 1]:
        start = time.perf_counter()
        phases.train_job(spec, plan["order"], job)
        times.append(time.perf_counter() - start)
        print(f"candidate {job['path']}: {times[-1]:.2f} s", flush=True)
    return times


def compare_all(config, variants: list[str], repeats: int, updates: dict, env_steps: int, chunks: int = 10) -> dict:
    """{variant: ([updates/s per repeat], [env steps/s per repeat])}.

    Within a repeat the variants take turns in ``chunks`` short slices of their updates and env steps, so
    that a machine changing speed (a shared VM does, by 2x within seconds) slows every variant alike and
    the ratio of two variants within a repeat is not the machine's drift.
    """
    backends = {v: _variant_backend(v, config) for v in variants}
    envs = {v: _variant_env(v, config) for v in variants}
    rates: dict = {v: ([], []) for v in variants}
    per_chunk = {v: max(1, updates[v] // chunks) for v in variants}  # at least one update per slice
    for k in range(repeats):
        spent = {v: [0.0, 0.0] for v in variants}
        actions = {}
        for v in variants:
            _start_updates(backends[v])
            actions[v] = np.array_split(_actions(envs[v], env_steps), chunks)
            envs[v].reset(seed=0)
        for c in range(chunks):
            for v in variants:
                spent[v][0] += _time_updates(backends[v], per_chunk[v])
                spent[v][1] += _time_env_steps(envs[v], actions[v][c])
        for v in variants:
            rates[v][0].append(per_chunk[v] * chunks / spent[v][0])
            rates[v][1].append(env_steps / spent[v][1])
            print(f"repeat {k} {v:>16}: {rates[v][0][-1]:8,.0f} updates/s {rates[v][1][-1]:8,.1f} env steps/s",
                  flush=True)
    return rates


def ratio_line(rates: dict, a: str, b: str) -> str:
    """``a`` over ``b``: the ratio of the medians, of the best repeats (the least disturbed, as timeit advises
    on a shared machine) and the median (range) of the per-repeat ratios."""
    parts = []
    for k, what in ((0, "updates/s"), (1, "env steps/s")):
        per_repeat = [x / y for x, y in zip(rates[a][k], rates[b][k])]
        parts.append(f"{statistics.median(rates[a][k]) / statistics.median(rates[b][k]):.2f}x {what} "
                     f"(best repeats {max(rates[a][k]) / max(rates[b][k]):.2f}x; per repeat: median "
                     f"{statistics.median(per_repeat):.2f}x, {min(per_repeat):.2f}-{max(per_repeat):.2f}x)")
    return f"{a} / {b}: " + ", ".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.perf", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="spring", help=f"one of {', '.join(BACKENDS)}")
    parser.add_argument("--all", action="store_true", help="every backend side by side, updates/s and env steps/s")
    parser.add_argument("--baseline", action="store_true", help="with --all: add mujoco-baseline (BASELINE_OPTIONS)")
    parser.add_argument("--updates", type=int, default=None, help="updates per repeat (default: per backend)")
    parser.add_argument("--env-steps", type=int, default=300, help="with --all: env steps per repeat")
    parser.add_argument("--repeats", type=int, default=5, help="repeats (with --training: candidates timed)")
    parser.add_argument("--training", default=None, metavar="METHOD",
                        help=f"time candidate trainings of a learned method ({', '.join(LEARNED_METHODS)})")
    parser.add_argument("--shape", type=int, default=11, help="with --training: the built-in contour (default 11)")
    add_sheet_args(parser)
    args = parser.parse_args(argv)
    with exit_on_user_error():
        if args.updates is not None:
            check_at_least("--updates", args.updates, 1)
        check_at_least("--repeats", args.repeats, 1)
        check_at_least("--env-steps", args.env_steps, 1)
        config = sheet_config_from_args(args)
        if args.training is not None:
            return _training_main(args, config)
        if args.all:
            variants = list(BACKENDS) + (["mujoco-baseline"] if args.baseline else [])
            counts = {v: args.updates or (2000 if v == "spring" else 200) for v in variants}
            rates = compare_all(config, variants, args.repeats, counts, args.env_steps)
            print(f"\nmesh={config.rows}x{config.cols}, medians of {args.repeats} repeats, gym task {ENV_TASK}")
            print(f"{'variant':>16} {'updates/s':>10} {'env steps/s':>12} {'best updates/s':>15} {'best env steps/s':>17}")
            for v, (ups, eps) in rates.items():
                print(f"{v:>16} {statistics.median(ups):10,.0f} {statistics.median(eps):12,.1f} {max(ups):15,.0f} "
                      f"{max(eps):17,.1f}")
            if "mujoco-baseline" in rates:
                print(ratio_line(rates, "mujoco", "mujoco-baseline"))
            return 0
        backend = make_backend(args.backend, config)
        updates = args.updates or (2000 if args.backend == "spring" else 200)
        rates = []
        for k in range(args.repeats):
            rates.append(measure_updates(backend, updates))
            print(f"repeat {k}: {rates[-1]:,.0f} updates/s")
        median = statistics.median(rates)
        print(f"backend={args.backend} mesh={config.rows}x{config.cols} median {median:,.0f} updates/s "
              f"({1e6 / median:.1f} us per update, dt={config.dt} s)")
        print(f"updates_per_s={median:.0f}")
    return 0


def _training_main(args, config) -> int:
    if args.training not in LEARNED_METHODS:
        raise unknown_choice("--training", args.training, LEARNED_METHODS)
    check_backend(args.backend)
    if args.shape not in BUILTIN_CONTOURS:
        raise unknown_choice("--shape", args.shape, list(BUILTIN_CONTOURS))
    times = measure_training(args.training, args.backend, config, args.shape, args.repeats)
    steady = times[1:] or times
    median = statistics.median(steady)
    print(f"method={args.training} backend={args.backend} shape={args.shape} mesh={config.rows}x{config.cols}: "
          f"median {median:.2f} s per candidate training over {len(steady)} (first {times[0]:.2f} s)")
    print(f"s_per_candidate={median:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
