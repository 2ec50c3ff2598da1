"""Reconstruction: the TSDF grid and its fusion kernels, surface coverage, and the occupancy grid
of the information-gain planner.
"""
