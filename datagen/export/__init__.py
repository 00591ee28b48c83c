"""Exports of scenes and datasets to other tools' formats."""
