from slungcli.cli import main

main()
