"""Transport: rays and walkers through Lévy packings (paper §II, §IV): the public functions
(:mod:`.observables`), the walker loops written once (:mod:`.kernels`), their records
(:mod:`.records`) and the steps that depend on the dimension (:mod:`.dimension`,
:mod:`.plane` in 2D)."""
