"""One factory per kind of house part: each turns a piece of the design into tagged solids on an
:class:`houses3k.mesh.assembly.Assembly`.
"""
