"""Tagged online episodes written straight into an SB3 buffer, each ending as the test says."""

from __future__ import annotations

from typing import Any

import numpy as np


class Online:
    """Writes tagged online episodes into a buffer: observation [episode, step, tag], action = step / 10."""

    def __init__(self, buf: Any, tag: float = 7.0) -> None:
        self.buf, self.tag, self.episode = buf, tag, 100

    def run(self, kind: str, length: int) -> None:
        """One episode of ``length`` steps ending as ``kind``: success, failure, truncated or abandoned."""
        self.episode += 1
        for t in range(length):
            last = t == length - 1
            obs = np.array([[self.episode, t, self.tag]], np.float32)
            nxt = obs + np.array([[0, 1, 0]], np.float32)
            done = last and kind != "abandoned"
            info: dict[str, Any] = {"is_success": last and kind in ("success", "truncated")}
            if last and kind == "truncated":
                info["TimeLimit.truncated"] = True  # success flag on at a time limit: never a success
            reward = 100.0 if last and kind == "success" else 0.0
            self.buf.add(obs, nxt, np.array([[t / 10]]), np.array([reward]), np.array([done]), [info])
        if kind == "abandoned":
            self.buf.abandon_episodes()
