"""Linear plant models beside the AMB rotor: the generic LTI plant (:mod:`.lti_plant`) and the
robust-control benchmark plants defined on it (:mod:`.definitions`)."""
