"""Model-validation studies of docs/model-validation.md (validations 6 and 10)."""
