"""Graded exercises for the HMAC book and the autograder that grades them (see README.md)."""
