"""Quasi-static plant model and time-stepping simulator of a series-hybrid shunting locomotive.

Reference: Z. Mašek, V. Lenoch, T. Lelek, "Simulation Model of Hybrid Shunting Locomotive",
Transactions on Electrical Engineering 5 (2016) 3, DOI 10.14311/TEE.2016.3.075 ("the paper").
Equation numbers in docstrings refer to it.
"""
