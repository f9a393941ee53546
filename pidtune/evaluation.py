"""`pidtune.evaluate(problem, gains)`: the reward of one gain set on each of a Problem's motions,
one rollout per motion (B = 1, as every reward pidtune reports is measured); `pidtune evaluate`
prints it."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class EvaluateResult:
  """`reward` the mean over the motions (each: minus the tracked joints' integral |e| dt; a crash
  the crash reward), `crashed` whether any crashed, `joint_error` each joint's mean integral, `gains`
  the set that ran ({joint: row}), `evaluations` each motion's `pidtune.sim.evaluate.Evaluation`
  (its traces with `traces=True`)."""

  reward: float
  crashed: bool
  joint_error: dict
  gains: dict
  evaluations: list

  def summary(self, problem) -> dict:
    """`pidtune evaluate --json`'s object: one motion's summary, or the task's with each target's."""
    evs = self.evaluations
    if len(evs) == 1 and problem.task.kind == "apples":
      return evs[0].summary()
    per = [e.summary() for e in evs]
    return {"robot": problem.robot.name, "task": problem.task.name, "reward": self.reward, "crashed": self.crashed,
            "joint_error": self.joint_error, "gains": self.gains,
            "per_target": [{"target": problem.task.targets[i].tolist(), "point": e["apple"], "reward": e["reward"],
                            "crashed": e["crashed"], "joint_error": e["joint_error"]} for i, e in enumerate(per)]}


def evaluate(problem, gains: dict | None = None, traces: bool = False) -> EvaluateResult:
  """`gains` ({joint: (Kp, Ki, Kd, terms...)}; the joints not named at the robot's defaults, a named
  joint the problem does not track added to its reward) rolled out on each of `problem`'s motions
  (`pidtune.problem.load_problem`). Checked (ValueError) before any simulation."""
  from pidtune.sim.evaluate import Evaluation

  given = dict(gains or {})
  if not set(given) <= set(problem.joints):
    problem = problem.with_joints(tuple(dict.fromkeys(problem.joints + tuple(given))))
  g = problem.gains_with(given)
  evs = [Evaluation(joints=problem.joints, gains=g[None], traj=problem.traj.take([i]),
                    result=problem.rollout(g[None], motions=[i], traces=traces))
         for i in range(len(problem))]
  per = [e.summary() for e in evs]
  return EvaluateResult(reward=float(np.mean([e["reward"] for e in per])), crashed=any(e["crashed"] for e in per),
                        joint_error={j: float(np.mean([e["joint_error"][j] for e in per])) for j in problem.joints},
                        gains=per[0]["gains"], evaluations=evs)
