"""The research beside the library: the paper's reproduction and the studies written for one
question each (research/README.md). Run from the repository root (``python -m research.<name>``);
it uses the library's public names only, and the library never imports it."""
