"""The paper's experiments, one module each: ``lissajous`` (Sec. 6.3), ``comparison`` (Sec. 6.1), ``optimization``
(Sec. 6.2), ``table_carry`` (Sec. 6.4). Each has ``run(out, ...) -> metrics`` that writes its results files."""
