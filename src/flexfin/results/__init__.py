"""What a run returns: the Result, its Dataset and NetCDF layout, and the
metrics (cycle means, coefficients, the periodicity test).

Modules: ``result`` (Result, open_result, the history Dataset),
``metrics`` (the paper's Eqs. 2-3 and the periodicity test), ``netcdf``
(the files: built in memory, written atomically, opened, their
attributes read).
"""
