from ncf.app.cli import main

main()
