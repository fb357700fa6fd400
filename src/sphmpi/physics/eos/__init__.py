"""Terms of the family 'eos'."""
