"""Experiments: protocols run on the simulator and the learners, numpy only.

:mod:`.grid` runs a grid of (setup x controller x seed) as batched rollouts on an executor
(:mod:`.executors`: in process, a process pool, Ray); :mod:`.sweep` is a parameter sweep on that grid;
:mod:`.calibration` the plant's calibration against the chapter's qualitative facts; :mod:`.compare`
the learning methods on the sensor-failure protocol of Section 5.5. Below them: the step contract and
rollout (:mod:`nfgrip_cli.sim`), the world (:mod:`nfgrip_cli.plant`) and the learners
(:mod:`nfgrip_cli.learn`).
"""
