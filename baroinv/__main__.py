from baroinv.cli import main

raise SystemExit(main())
