"""Instruction templates (data files): one YAML file per task family; see docs/templates.md."""
