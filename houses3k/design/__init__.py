"""Sampling a house design: the sampler, and the roofline (eave, ridge and surface heights) that the
sampler and the roof parts share.
"""
