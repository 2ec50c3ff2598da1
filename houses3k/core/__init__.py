"""Infrastructure that knows nothing of houses: atomic writes, the executor seam, seeding, CLI arguments,
versions and the released dataset's record. Imports nothing of the project.
"""
