from autocomplete3d.cli import main

raise SystemExit(main())
