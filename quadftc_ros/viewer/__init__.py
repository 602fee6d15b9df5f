"""The live view of a trial, a bag or a study member (rerun; the optional live extra)."""
