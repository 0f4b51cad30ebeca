"""Meshes: data model, I/O and generators."""

from polyfem.lazy import lazy_names

# each name loads with its submodule when first used (start-up time)
__getattr__, __dir__ = lazy_names(__name__, {
    "io": ["from_meshio", "read_mesh", "read_ovm", "to_meshio", "write_mesh"],
    "mesh": ["Mesh"],
    "ragged": ["Ragged"],
})

__all__ = ["Mesh", "Ragged", "read_mesh", "read_ovm", "write_mesh", "to_meshio", "from_meshio"]
