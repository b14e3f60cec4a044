import sys

from jaxtransport.cli import main

sys.exit(main())
