"""Output languages.  Each backend turns ir.Function bodies into files."""
