"""``python -m ridecalc`` and the ``ridecalc`` console command.

The CLI's imports run inside the guard, so a Ctrl-C while they load is an "interrupted", not a
traceback.
"""

import sys


def main() -> None:
    try:
        from ridecalc.cli import main as cli_main

        code = cli_main()
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        code = 130
    sys.exit(code)


if __name__ == "__main__":
    main()
