"""Ground-truth feature tracks: body-attached 3D points observed in rendered views."""
