"""service/vaora."""
