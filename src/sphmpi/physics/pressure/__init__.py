"""Terms of the family 'pressure'."""
