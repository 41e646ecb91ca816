"""The thesis's FCN baseline (Perez-Higueras et al., ICRA 2018): a costmap U-Net path map,
followed greedily, and FCN-RRT*.

A small fully convolutional network reads the robot's local goal-aligned costmap (the env's
``observation="dict"`` image: obstacles, people, people vx / vy, goal) plus three planes
computed from the vector part (per-cell distance to the goal, and the cell's x and y
coordinates) and predicts, per cell, the probability that the demonstrated path passes
through it.

- **Labels**: the demonstration's *executed* future path (positions ``t..T``) rasterised as
  a polyline in the robot's frame at step ``t``. Unlike the expert's plan at ``t`` it is what
  the expert actually did (plans are replanned every few steps and their tails are never
  driven), it needs only :class:`~seqgail_algo.common.demonstrations.Demonstration` and it ends
  at the goal.
- **Loss**: per-pixel binary cross-entropy with a positive-class weight (path cells are
  ~1.4 % of the image); by default the square root of the training set's negative/positive
  ratio (~8 on the room dataset), a middle ground between plain BCE and the full ratio
  (~69), not tuned by a sweep: the policy only needs the ranking of directions, not
  calibrated probabilities. Mirror images (y -> -y) double the data.
- **Policy**: greedy following (:meth:`FCN.predict`). Each allowed move is scored by the
  predicted probability averaged along a ray of ``lookahead`` metres in its heading
  (the lattice end points, 0.125-0.25 m from the centre, fall in the cells next to the
  robot, too close to tell directions apart); ties (the two step lengths of one heading) go
  to the larger progress towards the goal; "stay" is taken only when no move is left.
  The FCN sees one instant, so pure greedy following walks into people;
  ``safety_margin`` adds a one-step clearance check against the costmap's people moved
  along their velocities (measured on 100 room test seeds: success 40 % -> 82 %, see
  ``benchmarks/fcn_quality.py``).
- **FCN-RRT*** (the paper's planner): :class:`FCNRRTStarExpert`, the repository's RRT*
  expert whose samples are drawn partly from the predicted map (:func:`fcn_biased_plan`);
  :mod:`crowdnav_env.planning.rrtstar` itself is not changed.

Modules: :mod:`~seqgail_algo.fcn.geometry` (frame, cells, rasterisation, the saved
:class:`~seqgail_algo.fcn.geometry.Geometry`), :mod:`~seqgail_algo.fcn.data` (replayed
demonstrations), :mod:`~seqgail_algo.fcn.network` (the U-Net), :mod:`~seqgail_algo.fcn.fcn`
(the model and its hyperparameters) and :mod:`~seqgail_algo.fcn.planner` (FCN-RRT*).
The FCN authors' own trained networks, rebuilt in torch from their Keras files, are in
:mod:`~seqgail_algo.fcn.upo` (with :mod:`~seqgail_algo.fcn.keras_import`).

Torch runs with its global thread settings; on a loaded machine ``torch.set_num_threads(1)``
makes single-observation :meth:`FCN.predict` far faster (4 ms instead of > 100 ms measured
on the shared 2-core box).

>>> import gymnasium as gym
>>> from seqgail_algo.fcn import FCN
>>> env = gym.make("CrowdNav-v0", observation="dict")
>>> model = FCN(env, demonstrations="crowdnav/room/rrtstar-v0", max_episodes=4, n_epochs=1)
>>> model = model.learn()
>>> obs, _ = env.reset(seed=2_000_000, options={"scenario_seed": 2_000_000})
>>> action, _ = model.predict(obs)
>>> env.action_space.contains(int(action))
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from seqgail_algo.common.lazy import lazy_exports

#: Public name -> its module (lazy: :mod:`.config` imports without torch).
_EXPORTS = {
    "FCN": "seqgail_algo.fcn.fcn",
    "FCNData": "seqgail_algo.fcn.data",
    "FCNRRTStarExpert": "seqgail_algo.fcn.planner",
    "cell_indices": "seqgail_algo.fcn.geometry",
    "fcn_biased_plan": "seqgail_algo.fcn.planner",
    "rasterize_path": "seqgail_algo.fcn.geometry",
    "to_local_frame": "seqgail_algo.fcn.geometry",
}

if TYPE_CHECKING:
    from seqgail_algo.fcn.data import FCNData
    from seqgail_algo.fcn.fcn import FCN
    from seqgail_algo.fcn.geometry import cell_indices, rasterize_path, to_local_frame
    from seqgail_algo.fcn.planner import FCNRRTStarExpert, fcn_biased_plan

__all__ = [
    "FCN",
    "FCNData",
    "FCNRRTStarExpert",
    "cell_indices",
    "fcn_biased_plan",
    "rasterize_path",
    "to_local_frame",
]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
