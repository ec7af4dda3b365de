"""Studies beyond the paper's single demonstrations (Koutras & Doulgeri 2020, sections V and
VI): generated demonstrations, the claims measured over many of them and their evidence. The
modules load on explicit import only; ``import dmpkit`` does not load this package."""
