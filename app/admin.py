"""Key administration on the database named by DATABASE_URL (migrated first if needed).

    python -m app.admin create-key --name NAME --role viewer|engineer|admin   # the key alone
    python -m app.admin list-keys
    python -m app.admin revoke-key ID [--last-admin]

Bad arguments exit 2 with a message on stderr; an unknown key id, or the last admin key
without ``--last-admin``, exits 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from pydantic import TypeAdapter, ValidationError

from app.config import Settings
from app.db.migrate import upgrade
from app.db.session import ensure_sqlite_folder, make_engine, make_session_factory
from app.errors import Conflict, NotFound
from app.schemas.auth import KeyName
from app.services import auth

CLI_ACTOR = "command line (app.admin)"
_NAME = TypeAdapter(KeyName)


def _name(value: str) -> str:
    try:
        return _NAME.validate_python(value)
    except ValidationError:
        raise argparse.ArgumentTypeError(
            "1 to 200 printable characters, no control characters"
        ) from None


def _key_id(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        n = 0
    if not 1 <= n <= 2**62:
        raise argparse.ArgumentTypeError(f"{value!r} is not a key id (see list-keys)")
    return n


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m app.admin", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    create = sub.add_parser("create-key", help="create a key; prints the key alone")
    create.add_argument("--name", required=True, type=_name, help="who or what uses it")
    create.add_argument("--role", required=True, choices=auth.ROLES)
    sub.add_parser("list-keys", help="id, role, name, created, last used, revoked")
    revoke = sub.add_parser("revoke-key", help="revoke a key by id")
    revoke.add_argument("id", type=_key_id)
    revoke.add_argument(
        "--last-admin",
        action="store_true",
        help="revoke it even if it is the last admin key (this command can make a new one)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)  # exits 2 on bad arguments
    url = Settings().database_url
    ensure_sqlite_folder(url)
    upgrade(url)
    engine = make_engine(url)
    session = make_session_factory(engine)()
    try:
        if args.command == "create-key":
            _, secret = auth.create_key(session, args.name, args.role, CLI_ACTOR)
            print(secret)
        elif args.command == "list-keys":
            print("id\trole\tname\tprefix\tcreated\tlast used\trevoked")
            for k in auth.list_keys(session):
                cells = [k.id, k.role, k.name, k.prefix, k.created_at, k.last_used_at, k.revoked_at]
                print("\t".join("-" if c is None else str(c) for c in cells))
        else:
            try:
                row = auth.revoke_key(session, args.id, last_admin=args.last_admin)
            except (NotFound, Conflict) as err:
                print(f"python -m app.admin: {err.message}", file=sys.stderr)
                return 1
            print(f"revoked key {row.id} ({row.name}, {row.role})", file=sys.stderr)
        return 0
    finally:
        session.close()
        engine.dispose()


if __name__ == "__main__":
    sys.exit(main())
