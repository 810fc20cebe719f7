"""Plugin module `diffusion` (placeholder: not implemented yet; registers nothing)."""
