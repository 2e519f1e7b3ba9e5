"""What a user describes: the Scene and its parts (render settings, camera, lights, materials,
objects, meshes), the TOML scene file, and the field checks that word every error."""
