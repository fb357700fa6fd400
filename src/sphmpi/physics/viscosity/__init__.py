"""Terms of the family 'viscosity'."""
