"""Sensing shared by both backends: LIDAR encoding and the critic's occupancy grid."""

from mjswarm.sensing.lidar import beam_directions, encode_lidar, lidar_scan
from mjswarm.sensing.occupancy import OccupancyRaster, self_channel

__all__ = ["OccupancyRaster", "beam_directions", "encode_lidar", "lidar_scan", "self_channel"]
