"""Datasets: scripted-expert episodes saved as Minari datasets, to fill the expert buffer from."""
