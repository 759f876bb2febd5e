"""Configuration: the schemas (one scenario node shared by every entry point), the component
groups generated from the registries, composition, and building objects from a config."""
