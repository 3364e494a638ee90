"""Fuzz suite (issue 13): hypothesis properties over every parser of files and of the editor's JSON API."""
