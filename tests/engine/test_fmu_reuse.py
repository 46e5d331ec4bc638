"""FMUs unpacked once per process for the systems that load them again (a sweep's points): the
folder is kept and shared by the next instance of the same file, a plain instance
unpacks and removes its own, and an instance that ended in Error or Fatal is not reused."""

import zipfile

from amb_cosim.orchestrator.engine.load.fmu import FmuInstance

from reference_fmus import reference_fmus


def test_a_reused_fmu_is_unpacked_once_and_kept():
    fmu = reference_fmus()["Dahlquist_2.0"]
    a = FmuInstance("d", fmu, reuse=True)
    a.close()
    assert a.folder.is_dir()  # kept for the next instance
    b = FmuInstance("d2", fmu, reuse=True)
    assert b.folder == a.folder
    b.close()
    plain = FmuInstance("d", fmu)
    assert plain.folder != a.folder
    plain.close()
    assert not plain.folder.exists() and a.folder.is_dir()


def test_another_file_content_is_another_folder(tmp_path):
    fmu = reference_fmus()["Dahlquist_2.0"]
    other = tmp_path / "Dahlquist.fmu"
    other.write_bytes(fmu.read_bytes())
    with zipfile.ZipFile(other, "a") as z:
        z.comment = b"changed"
    a, b = FmuInstance("d", fmu, reuse=True), FmuInstance("e", other, reuse=True)
    try:
        assert a.folder != b.folder
    finally:
        a.close()
        b.close()


def test_an_instance_that_failed_is_not_reused():
    fmu = reference_fmus()["Dahlquist_2.0"]
    a = FmuInstance("d", fmu, reuse=True)
    a.state = "error"  # as after a call that returned fmi2Error
    a.close()
    b = FmuInstance("d", fmu, reuse=True)
    try:
        assert b.folder != a.folder
    finally:
        b.close()
