#!/bin/sh
# SPDX-License-Identifier: GPL-2.0-or-later
# mkrepo.sh DIR [DEB...]: makes DIR a local apt repository (a flat one, "deb [trusted=yes] file:DIR ./"):
# copies the given .debs into it, then indexes every .deb there, all versions kept (dpkg-scanpackages
# --multiversion: Packages, Packages.gz; apt-ftparchive release: Release). Needs dpkg-dev and apt-utils.
# Unsigned: trusted=yes is for a directory on the machine itself (or one you control), not a download.
set -eu
[ $# -ge 1 ] || { echo "usage: mkrepo.sh DIR [DEB...]" >&2; exit 2; }
DIR=$1
shift
mkdir -p "$DIR"
[ $# -eq 0 ] || cp "$@" "$DIR"/
cd "$DIR"
ls ./*.deb >/dev/null 2>&1 || { echo "mkrepo.sh: no .deb in $DIR" >&2; exit 1; }
dpkg-scanpackages --multiversion . /dev/null >Packages 2>scan.err || { cat scan.err >&2; exit 1; }
rm -f scan.err
gzip -9nkf Packages
apt-ftparchive release . >Release
echo "mkrepo.sh: $(grep -c '^Package:' Packages) packages indexed in $(pwd); apt source line:"
echo "deb [trusted=yes] file:$(pwd) ./"
