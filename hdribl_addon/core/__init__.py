"""Pure numpy + OpenImageIO maths of hdribl.

Nothing in this package imports ``bpy`` or ``gpu``: every function here is the fp64 reference
that a GPU pass is tested against, and can be used from plain Python.
"""
