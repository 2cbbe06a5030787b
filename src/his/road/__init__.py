"""Road inputs under each wheel: isolated bump/pothole (eq 3.17), sines with noise (eq 3.18)."""

from his.road.profiles import BumpRoad, FlatRoad, SineRoad, bump_profile, road_from_config

__all__ = ['BumpRoad', 'FlatRoad', 'SineRoad', 'bump_profile', 'road_from_config']
