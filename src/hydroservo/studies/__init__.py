"""Studies: computations that return typed records, with Markdown and figure renderers the report wires in."""
