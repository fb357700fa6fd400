"""Terms of the family 'body_force'."""
