"""``train(config)``: one run from the config to the run folder, resumable after a crash."""

from __future__ import annotations

import importlib
import platform
import shutil
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap._deps import require
from r2wrap.errors import InvalidParameterError
from r2wrap.training.checkpoint import latest_checkpoint, write_checkpoint
from r2wrap.training.config import TrainConfig
from r2wrap.training.envs import env_maker
from r2wrap.training.evaluation import SuccessEvalCallback
from r2wrap.training.rng import ResetSnapshot
from r2wrap.training.run import RunFolder, default_run_dir
from r2wrap.training.state import find_schedules, load_state, save_state

require("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback, ProgressBarCallback  # noqa: E402

from r2wrap.sb3._gamma import check_buffer_gamma  # noqa: E402

__all__ = ["TrainResult", "resume_config", "train"]

#: Free space asked for beyond two checkpoints (the new one is written before the old goes).
SPACE_MARGIN = 64 * 2**20


@dataclass
class TrainResult:
    """What :func:`train` returns."""

    run: RunFolder
    history: list[dict[str, Any]]
    summary: dict[str, Any]
    resumed_from: Path | None = None
    checkpoints: list[Path] = field(default_factory=list)

    @property
    def final_success_rate(self) -> float:
        """The success rate of the last evaluation."""
        return float(self.history[-1]["success_rate"])


class _Progress(ProgressBarCallback):
    """SB3's progress bar over the whole run (a resumed run starts at its step), showing the latest success rate.

    Note:
        SB3's bar counts this ``learn()`` call's steps, one ``num_envs`` per ``on_step``, on a
        ``tqdm.rich`` display; this one is plain tqdm on stderr (the lines ``r2wrap train`` prints stay
        readable), set to ``num_timesteps`` at every step, so a resumed run and a learner without env
        rollouts (``bconly``) count right. SB3's closing (refresh, close) is kept.
    """

    def __init__(self, total: int, enabled: bool, desc: str) -> None:
        super().__init__()
        self.total, self.enabled, self.desc = total, enabled, desc
        self.pbar: Any = None

    def _on_training_start(self) -> None:
        tqdm = require("tqdm").tqdm
        self.pbar = tqdm(
            total=self.total,
            initial=self.num_timesteps,
            unit="step",
            desc=self.desc,
            disable=not self.enabled,
            dynamic_ncols=True,
            file=sys.stderr,
        )

    def show(self, row: dict[str, Any]) -> None:
        if self.pbar is not None:
            self.pbar.set_postfix(success=f"{row['success_rate']:.2f}", at=row["step"], refresh=True)

    def _on_step(self) -> bool:
        if self.pbar is not None:
            self.pbar.update(self.num_timesteps - self.pbar.n)
        return True

    def _on_training_end(self) -> None:
        if self.pbar is not None:
            self.pbar.update(self.num_timesteps - self.pbar.n)
            super()._on_training_end()


class _Checkpoints(BaseCallback):
    """Checkpoint at the first episode boundary at or after every ``every`` steps, and at the end.

    Note:
        SB3 calls ``on_step`` before it stores the transition and before the gradient step, so the
        checkpoint is written at the next ``on_rollout_start``, when step k is fully processed
        (stored, relabelled, trained on); resuming then starts with step k+1 exactly. A learner
        without env rollouts (``bconly``) is checkpointed in ``on_step``. Not SB3's
        ``CheckpointCallback``: that one saves the model (and optionally the buffer) inside
        ``on_step``, every ``save_freq`` calls, into files written in place; a resume from it would
        miss the step being processed, and a crash mid-write leaves a broken file.
        ``save`` writes the whole run state crash-safely instead
        (:func:`r2wrap.training.checkpoint.write_checkpoint`: a temporary folder, renamed).
    """

    def __init__(self, save: Callable[[bool], Path], every: int) -> None:
        super().__init__()
        self.save, self.every = save, int(every)
        self._ended_episode = False
        self.written: list[Path] = []

    def _init_callback(self) -> None:
        self._next = (self.num_timesteps // self.every + 1) * self.every if self.every else None

    def _due(self) -> bool:
        return self._next is not None and self.num_timesteps >= self._next

    def _write(self, boundary: bool) -> None:
        self.written.append(self.save(boundary))
        if self.every:
            self._next = (self.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        dones = self.locals.get("dones")
        if dones is None:  # no env rollouts
            if self._due():
                self._write(True)
            return True
        self._ended_episode = bool(np.all(dones))
        return True

    def _on_rollout_start(self) -> None:
        if self._ended_episode and self._due():
            self._write(True)
        self._ended_episode = False

    def _on_training_end(self) -> None:
        self.written.append(self.save(self._ended_episode))


def _registry() -> Any:
    return importlib.import_module("r2wrap.baselines")


def _load_demos(dataset_id: str | None, episodes: int | None = None, env: Any = None) -> Any:
    if dataset_id is None:
        return None
    datasets = importlib.import_module("r2wrap.datasets")
    dataset = datasets.load(dataset_id)
    if episodes is not None:
        dataset = list(dataset.iterate_episodes(range(min(episodes, dataset.total_episodes))))
    # raw sparse rewards: the R² methods relabel them in their buffers, the others keep them raw
    # in the env's observation form (Meta-World's relative_features extends the raw observations)
    return datasets.fit_to_env(datasets.to_transitions(dataset, bonus=0), env)


def _buffer_bytes(model: Any) -> int:
    buf = getattr(model, "replay_buffer", None)
    if buf is None:
        return 0
    arrays = [v for v in vars(buf).values() if isinstance(v, np.ndarray)]
    for v in vars(buf).values():  # DictReplayBuffer / HerReplayBuffer: one array per observation key
        if isinstance(v, dict):
            arrays += [a for a in v.values() if isinstance(a, np.ndarray)]
    return sum(a.nbytes for a in arrays)


def _model_bytes(model: Any) -> int:
    return sum(p.numel() * p.element_size() * 4 for p in model.policy.parameters())  # weights + Adam moments


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("r2wrap", "stable_baselines3", "torch", "gymnasium", "numpy", "metaworld"):
        mod = sys.modules.get(name)
        if mod is not None:
            out[name] = str(getattr(mod, "__version__", "?"))
    return out


def resume_config(run_dir: str | Path, **changes: Any) -> TrainConfig:
    """The config of an existing run folder, with ``steps`` (only) changeable.

    Raises:
        InvalidParameterError: not a run folder, or a change other than ``steps``.
    """
    run = RunFolder(run_dir)
    saved = run.read_config()
    stored = saved.get("options", saved)
    cfg = TrainConfig.from_dict({**stored, "run_dir": str(run.path)})
    bad = sorted(k for k, v in changes.items() if k != "steps" and v is not None and v != getattr(cfg, k, v))
    if bad:
        raise InvalidParameterError(
            f"--resume continues a run with its own settings; these cannot change: {bad} "
            "(only --steps can, to extend a run)"
        )
    if changes.get("steps") is not None:
        cfg = cfg.replace(steps=changes["steps"])
    return cfg


def _summary(
    cfg: TrainConfig, history: list[dict[str, Any]], run: RunFolder, elapsed: float, sessions: int, num_timesteps: int
) -> dict[str, Any]:
    rates = [float(r["success_rate"]) for r in history]
    last = history[-1] if history else {}
    return {
        "task": cfg.task,
        "method": cfg.method,
        "demos": cfg.demos,
        "seed": cfg.seed,
        "steps": cfg.steps,
        "num_timesteps": num_timesteps,
        "complete": num_timesteps >= cfg.steps,
        "eval_episodes": cfg.eval_episodes,
        "evaluations": len(history),
        "final_success_rate": last.get("success_rate"),
        "final_successes": last.get("successes"),
        "final_ci95": [last.get("ci_low"), last.get("ci_high")],
        "mean_success_last_3": float(np.mean(rates[-3:])) if rates else None,
        "best_success_rate": max(rates) if rates else None,
        "wall_time_s": round(elapsed, 1),
        "eval_time_s": round(sum(float(r.get("eval_seconds", 0.0)) for r in history), 1),
        "env_steps_per_s": round(num_timesteps / elapsed, 1) if elapsed > 0 else None,
        "sessions": sessions,
        "run_dir": str(run.path),
        "versions": _versions(),
    }


def train(config: TrainConfig, *, resume: bool = False, echo: Callable[[str], None] | None = None) -> TrainResult:
    """Train one run and write its folder (see :class:`~r2wrap.training.run.RunFolder`).

    Note:
        With ``resume=True``, ``config.run_dir`` must be a run folder: the model, replay buffer,
        schedules, generators and evaluation history come back from its last checkpoint, the rows of
        ``curve.csv`` written after that checkpoint are dropped (they are evaluated again, at the
        same steps), and training continues to ``config.steps``. A folder that cannot be written, or
        a disk that cannot hold two checkpoints, is refused before any training.

    Raises:
        InvalidParameterError: an unknown task, method or dataset, bad settings, an unwritable run
            folder, too little free space, or ``resume`` on a folder without a checkpoint.
        CheckpointWriteError: a checkpoint could not be written during the run (the last good one is kept).
    """
    echo = echo or (lambda _msg: None)
    reg = _registry()
    if config.method not in reg.METHODS:
        raise InvalidParameterError(f"unknown method {config.method!r}; valid: {', '.join(reg.METHODS)}")
    resolved = {**reg.defaults(config.method), **config.hyper}
    make = env_maker(config.task, config.env_options, {k: resolved.get(k) for k in ("gamma", "horizon")})
    run_path = Path(config.run_dir) if config.run_dir else default_run_dir(config.task, config.method, config.seed)
    run = RunFolder(run_path)
    checkpoint: Path | None = None
    if resume:
        checkpoint = latest_checkpoint(run.checkpoints)
        if checkpoint is None:
            raise InvalidParameterError(f"nothing to resume: {str(run.path)!r} holds no complete checkpoint")
    created = not run.path.exists()
    run.prepare()
    echo(f"run folder: {run.path}")
    torch = require("torch")
    threads = torch.get_num_threads()
    try:
        if config.threads:
            torch.set_num_threads(config.threads)
        return _run(config.replace(run_dir=str(run.path)), reg, make, run, checkpoint, echo)
    except BaseException:
        if created and not resume and latest_checkpoint(run.checkpoints) is None and not run.curve_csv.exists():
            _remove_empty_run(run.path, keep=None if config.run_dir else Path("runs"))
        raise
    finally:
        torch.set_num_threads(threads)


def _remove_empty_run(path: Path, keep: Path | None) -> None:
    """Remove a run folder that holds nothing worth keeping, and the default parents it emptied."""
    shutil.rmtree(path, ignore_errors=True)
    if keep is None:
        return
    for parent in path.parents:
        if parent == keep.parent:
            break
        try:
            parent.rmdir()
        except OSError:
            break


def _run(
    cfg: TrainConfig,
    reg: Any,
    make: Callable[[int], Any],
    run: RunFolder,
    checkpoint: Path | None,
    echo: Callable[[str], None],
) -> TrainResult:
    env = ResetSnapshot(make(cfg.seed))
    demos = _load_demos(cfg.demos, cfg.demo_episodes, env)
    model, method_callbacks = reg.build(
        cfg.method, env, demos=demos, seed=cfg.seed, hyper=dict(cfg.hyper), tensorboard_log=str(run.tensorboard)
    )
    ckpt_size = _buffer_bytes(model) + _model_bytes(model)
    run.check_free_space(2 * ckpt_size + SPACE_MARGIN)
    run.write_config({"options": cfg.to_dict(), "resolved_hyper": {**reg.defaults(cfg.method), **cfg.hyper}})

    history: list[dict[str, Any]] = []
    elapsed_before, sessions = 0.0, 1
    if checkpoint is not None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            state = load_state(checkpoint, model, method_callbacks)
        for w in caught:
            echo(f"warning: {w.message}")
        history = list(state["history"])
        elapsed_before, sessions = float(state.get("elapsed", 0.0)), int(state.get("sessions", 1)) + 1
        echo(f"resumed {run.path} from {checkpoint.name} (step {model.num_timesteps})")
    run.write_curve(history)

    start = time.perf_counter()
    all_callbacks: list[Any] = list(method_callbacks)

    def extra() -> dict[str, Any]:
        out: dict[str, Any] = {}
        done = getattr(model, "ep_success_buffer", None)
        if done:  # the training episodes' success, the same for every method (ζ is R²'s own count)
            out["train_success"] = float(sum(done) / len(done))
        schedules = find_schedules(model, method_callbacks)
        if schedules:
            s = next(iter(schedules.values()))
            out.update(bonus=float(s.value), zeta=float(s.success_rate))
        return out

    def on_eval(row: dict[str, Any]) -> None:
        progress.show(row)
        run.write_curve(history)

    def save(boundary: bool) -> Path:
        elapsed = elapsed_before + time.perf_counter() - start
        extra_state = {"history": history, "elapsed": elapsed, "sessions": sessions, "at_episode_boundary": boundary}
        meta = {
            "num_timesteps": int(model.num_timesteps),
            "evaluations": len(history),
            "last_success_rate": history[-1]["success_rate"] if history else None,
            **extra(),
        }
        return write_checkpoint(
            run.checkpoints, model.num_timesteps, lambda d: save_state(d, model, method_callbacks, extra_state), meta
        )

    progress = _Progress(cfg.steps, cfg.progress, desc=f"{cfg.method} {cfg.task}")
    evaluator = SuccessEvalCallback(
        lambda: make(cfg.resolved_eval_seed), cfg.eval_every, cfg.eval_episodes, history, extra=extra, on_eval=on_eval
    )
    checkpoints = _Checkpoints(save, cfg.checkpoint_every)
    all_callbacks += [progress, evaluator, checkpoints]
    remaining = cfg.steps - int(model.num_timesteps)
    # The buffers were given γ by the builder; refuse one that is not the model's before any step.
    # Episodes are cut explicitly here: a fresh run starts with none running, and a resume that
    # cannot put the env back abandoned them in load_state; learn() then continues the rest.
    check_buffer_gamma(model)
    if remaining > 0:
        model.learn(
            remaining,
            callback=all_callbacks,
            reset_num_timesteps=checkpoint is None,
            tb_log_name="sb3",
            progress_bar=False,
        )
    model.save(run.model_zip)
    elapsed = elapsed_before + time.perf_counter() - start
    summary = _summary(cfg, history, run, elapsed, sessions, int(model.num_timesteps))
    run.write_curve(history)
    run.write_summary(summary)
    run.write_plot(history, title=f"{cfg.method} on {cfg.task} (seed {cfg.seed})", label=cfg.method)
    return TrainResult(run, history, summary, resumed_from=checkpoint, checkpoints=checkpoints.written)
