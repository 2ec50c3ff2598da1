"""The floor that houses3k, scanrl and benchmark stand on, and that knows none of them: atomic
writes, the executor seam (local processes or Ray), the machine record, typed path problems,
config options, seeding, CLI arguments and the command runner, the extras and their modules, the
package's version. It imports nothing of the project (``tests/test_layers.py`` holds this).
"""
