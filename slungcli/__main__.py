from slungcli.cli import entry

entry()
