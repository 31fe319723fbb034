"""AMCL as nav2 users know it: nav2_amcl's parameters, defaults and update cycle, built from
small parts in the manner of beluga.

| module | one job |
|---|---|
| `params` | every nav2 AMCL parameter with nav2's default; nav2 YAML files (`amcl: ros__parameters:`) |
| `motion_model` | the differential odometry model (alpha1..alpha4), sampled for all particles at once |
| `scan` | a LaserScan -> the beams nav2 scores (range limits, `max_beams`, laser mounting, optional deskew) |
| `likelihood_field` | the distance transform and the likelihood-field models (`likelihood_field`, `likelihood_field_prob`) |
| `beam_model` | the beam model, expected ranges ray-cast for all particles x beams |
| `kld` | KLD-sampling: the particle count from the occupied histogram bins |
| `resampling` | low-variance resampling, the KLD-sized resampler |
| `recovery` | augmented MCL (w_slow / w_fast) and uniform poses over free space |
| `clusters` | nav2's particle clusters and their statistics |
| `filter` | the `Localizer` registered as method `amcl` |
"""

from stack.amcl.filter import Amcl
from stack.amcl.params import AmclParams, load_nav2_yaml, resolve_params

__all__ = ["Amcl", "AmclParams", "load_nav2_yaml", "resolve_params"]
