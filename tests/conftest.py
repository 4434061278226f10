import os
import tempfile

# Keep FFTW wisdom of test runs away from the user's cache.
os.environ.setdefault("SWEEPIB_CACHE", os.path.join(tempfile.gettempdir(), "sweepib-test-cache"))
