"""Terms of the family 'density'."""
