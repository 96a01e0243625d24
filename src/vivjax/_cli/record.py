"""``vivjax record import META.toml -o RECORD.h5`` and ``vivjax record check RECORD.h5``:
a tank's CSV files to a record (:func:`vivjax._io.record_import.import_record`, its output
claimed with :func:`vivjax._io.files.claim_output`), and a record checked against the schema
(:func:`vivjax._io.records.validate_record`)."""

from __future__ import annotations

from vivjax._cli import add_debug

HELP = "towing-tank records: import a tank's CSV files (metadata TOML), check a record"


def add_arguments(parser) -> None:
    rec = parser.add_subparsers(dest="record_verb", required=True, metavar="ACTION")
    imp = rec.add_parser(
        "import",
        help="a tank's CSV files to a record: steady interval, zero, drift, low-pass, resampling",
        description="Import a tank's CSV files described by a metadata TOML into a record "
        "(docs/records.md, 'Importing a tank file').",
    )
    imp.add_argument("metadata", help="import metadata (TOML): model, channels, runs, processing")
    imp.add_argument("-o", "--output", required=True, help="record (HDF5) to write")
    chk = rec.add_parser("check", help="validate a record file (HDF5) against the schema")
    chk.add_argument("record", help="record file (HDF5)")
    for sub_parser in (imp, chk):
        add_debug(sub_parser)


def record_from_args(args) -> int:
    from vivjax._io.record_import import check_record, import_record

    if args.record_verb == "import":
        record = import_record(args.metadata, args.output, verbose=True)
        print(f"wrote {args.output}: {len(record.runs)} runs, {record.kind}")
    else:
        check_record(args.record)
        print(f"{args.record}: a valid record")
    return 0
