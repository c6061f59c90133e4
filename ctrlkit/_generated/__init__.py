"""Modules written by derivations/; never edited by hand."""
