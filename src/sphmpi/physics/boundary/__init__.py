"""Terms of the family 'boundary'."""
