"""``traction interfaces``: list the traction_msgs message types."""

from __future__ import annotations

import argparse

HELP = "list the traction_msgs message types"


def run(args: argparse.Namespace) -> int:
    """List the message types of the topic contract with their fields."""
    import traction_msgs.msg as m

    names = sorted(n for n in dir(m) if n[:1].isupper() and not n.startswith("_"))
    for name in names:
        cls = getattr(m, name)
        fields = cls.get_fields_and_field_types()
        print(f"traction_msgs/msg/{name}")
        if args.verbose:
            for field, typ in fields.items():
                print(f"    {typ} {field}")
    return 0


def build(p: argparse.ArgumentParser) -> None:
    p.add_argument("-v", "--verbose", action="store_true", help="also print every field")
