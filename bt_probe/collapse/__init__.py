"""Collapse detection: probe profiles, features, the threshold rule and the SVM, datasets."""
