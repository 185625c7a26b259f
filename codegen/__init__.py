"""bottomfollow code generation: jinja2 templates for the C controller."""
