"""`python -m slungcli`: the `slung` command (slungcli._startup.run: its signal handlers and
streams first)."""

from slungcli._startup import run

if __name__ == "__main__":
    run()
