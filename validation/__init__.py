"""Judging and showing: checks, verdicts, reports, recordings, gates and the command line.

The only package of the project that writes files.
"""
