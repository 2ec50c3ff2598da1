"""The data the generator works on: house ids, the style vocabulary, materials, the design types and
the in-memory house.
"""
