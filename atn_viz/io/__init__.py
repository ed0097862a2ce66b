"""Reading and writing files: guideway and scenario TOML, CSV tables, meshes."""
