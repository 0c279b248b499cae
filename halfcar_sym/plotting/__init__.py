"""Every figure the commands and the report draw (matplotlib, imported only when drawing)."""
