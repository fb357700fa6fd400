"""Terms of the family 'transport': how particles are advected."""
