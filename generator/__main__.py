"""`python -m gen_rp` and the `gen-rp` command: gen_rp.cli, with Ctrl-C one line even
while the modules (SymPy) are still being imported."""
import sys


def main(argv=None) -> int:
    try:
        from .cli import main as cli_main
    except KeyboardInterrupt:
        print("gen-rp: error: interrupted", file=sys.stderr)
        return 130
    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
