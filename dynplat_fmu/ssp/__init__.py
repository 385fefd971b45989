"""SSP 1.0 system descriptions: the data model (model.py), the writer, the
parser (XML -> System, parse.py) and the reader (archives, FMUs, schema validation, reader.py)."""
