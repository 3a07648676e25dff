"""Small URDFs built from joint lists (tests build their robots from rules, not files). A module
of its own, not conftest: test modules import from it, and `conftest` is a name every test folder
may have."""

CONTACT = {
    "finger": '<contact><lateral_friction value="0.7"/><spinning_friction value="0.2"/>'
    '<stiffness value="500"/><damping value="50"/><friction_anchor/></contact>',
}


def urdf_text(joints, contacts=None, name="test_robot", doctype=""):
    """joints: (name, type, parent, child) or (..., extra_xml); extra_xml defaults to a z axis and
    limits [-1, 1] for revolute/prismatic joints. contacts: link name -> `<contact>` xml."""
    contacts = contacts or {}
    links = []
    for j in joints:
        for link in (j[2], j[3]):
            if link not in links:
                links.append(link)
    out = ['<?xml version="1.0"?>', doctype, f'<robot name="{name}">']
    for link in links:
        out.append(
            f'<link name="{link}">{contacts.get(link, "")}'
            '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        )
    for j in joints:
        jname, jtype, parent, child = j[:4]
        if len(j) > 4:
            extra = j[4]
        elif jtype in ("revolute", "prismatic"):
            extra = '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
        else:
            extra = '<axis xyz="0 0 1"/>' if jtype == "continuous" else ""
        out.append(
            f'<joint name="{jname}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.1"/>{extra}</joint>'
        )
    out.append("</robot>")
    return "\n".join(out)
