"""Linear loop analysis from the same components the FMUs use (Lantto 1999 Sec 3.2-3.4, App. A)."""
