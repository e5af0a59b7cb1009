"""Data access, one module per aggregate: the only code outside app/db that builds SQL.

Each function takes a Session (or a Connection, for the hot Core reads) and runs inside the
caller's transaction unless its docstring says it opens one."""
