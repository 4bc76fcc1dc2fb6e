#!/usr/bin/env bash
# The two public-domain portraits the front end is checked on: scikit-image's astronaut.png
# (Debian python3-skimage) and matplotlib's grace_hopper.jpg (Debian python-matplotlib-data).
# Installed if present, else the two packages are downloaded (apt-get download: no root, no
# dependencies) and only the images unpacked into build/data/portraits. Prints the folder;
# prints nothing and exits 1 when neither works.
set -euo pipefail
cd "$(dirname "$0")/.."
dest="build/data/portraits"
mkdir -p "$dest"
want=(
  "astronaut.png python3-skimage /usr/lib/python3/dist-packages/skimage/data/astronaut.png"
  "grace_hopper.jpg python-matplotlib-data /usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg"
)
for w in "${want[@]}"; do
  read -r name package path <<<"$w"
  [ -s "$dest/$name" ] && continue
  if [ -s "$path" ]; then cp "$path" "$dest/$name"; continue; fi
  tmp=$(mktemp -d)
  if (cd "$tmp" && apt-get download "$package" >/dev/null 2>&1); then
    dpkg-deb --fsys-tarfile "$tmp"/*.deb | tar -x -C "$tmp" ".$path" 2>/dev/null || true
    [ -s "$tmp$path" ] && mv "$tmp$path" "$dest/$name"
  fi
  rm -rf "$tmp"
  [ -s "$dest/$name" ] || { echo "portraits: could not get $name from the Debian package $package" >&2; exit 1; }
done
echo "$PWD/$dest"
