"""Terms of the family 'density_diffusion'."""
