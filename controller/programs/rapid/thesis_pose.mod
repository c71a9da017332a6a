! The thesis's loop (appendix B, corrected) with the target's orientation (issue 26; the thesis's chapter 5:
! "not only the position but also the orientation of the TCP could be specified following the same procedure").
! The same file semaphores; the buffer holds "X:Y:Z" (mm) or "X:Y:Z:RX:RY:RZ" (mm, degrees): the relative rotation
! as ZYX Euler angles, R = Rz(RZ) Ry(RY) Rx(RX), expressed in Wobj_camera (the left camera's frame) like the
! position, turning the tool about its TCP. A 3-field frame is a position-only move (ReadStr returns EOF for the
! missing fields, which do not convert: the rotation is reset to zero before each frame, unlike the position's
! variables, which keep their value on a failed conversion as appendix B's do).
!
! As the manuals advise for reorienting moves: ConfJ \Off (the robot may take another axis 4/6 quarter turn: the
! controller names it, event 90030) and SingArea \Wrist; the wrist is supervised before each move (CalcJointT):
! a rotation past a joint limit, or into axis 5's singular band, is not applied (an ErrWrite \W event names it)
! and the robot moves by the position alone. The turn applies to the orientation last commanded (oGoal), not to
! CRobT's, so that a turn the robot has not finished when the next frame comes is not lost. The turn and the
! supervision are the system module PoseWrist's (pose_wrist.sys, loaded with this module).

MODULE PoseModule

    TASK PERS wobjdata Wobj_camera:=[FALSE,TRUE,"",[[0,0,0],[1,0,0,0]],[[0,0,2000],[0,0.707106781,0.707106781,0]]];

    CONST robtarget pHome:=[[-277.49,158.75,1495.41],[0.978243,-0.000442788,-0.00037621,0.207462],[-1,0,0,0],
        [9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];

    ! The buffer's file name, a parameter of the program (the twin sets it: twin consumer --buffer)
    PERS string bufferFile:="Coordinates.txt";

PROC main()
    VAR iodev file;
    VAR num X;
    VAR num Y;
    VAR num Z;
    VAR num RX;
    VAR num RY;
    VAR num RZ;
    VAR string str1;
    VAR string str2;
    VAR string str3;
    VAR string str4;
    VAR string str5;
    VAR string str6;
    VAR bool ok1;
    VAR bool ok2;
    VAR bool ok3;
    VAR bool ok4;
    VAR bool ok5;
    VAR bool ok6;
    VAR robtarget pCurrent;
    VAR robtarget pTarget;
    VAR orient oGoal;
    VAR num UPDATE;

    ConfJ \Off;
    SingArea \Wrist;
    MoveL pHome, v100, fine, tool0\WObj:=Wobj_camera;
    oGoal:=CRobT(\Tool:=tool0 \WObj:=Wobj_camera).rot;

    WHILE TRUE DO
        UPDATE:=0;
        WHILE UPDATE=0 DO
            IF IsFile("pc1:/Users/Ignacio/Documents/MATLAB/semaphoreA.txt")=FALSE THEN
                WaitTime 0.01;
                UPDATE:=0;
            ELSE
                RemoveFile "pc1:/Users/Ignacio/Documents/MATLAB/semaphoreA.txt";
                Open "pc1:"\File:="Users/Ignacio/Documents/MATLAB/" + bufferFile, file\Read;
                str1:=ReadStr(file\Delim:=":");
                str2:=ReadStr(file\Delim:=":");
                str3:=ReadStr(file\Delim:=":");
                str4:=ReadStr(file\Delim:=":");
                str5:=ReadStr(file\Delim:=":");
                str6:=ReadStr(file\Delim:=":");
                ok1:=StrToVal(str1, X);
                ok2:=StrToVal(str2, Y);
                ok3:=StrToVal(str3, Z);
                RX:=0;
                RY:=0;
                RZ:=0;
                ok4:=StrToVal(str4, RX);
                ok5:=StrToVal(str5, RY);
                ok6:=StrToVal(str6, RZ);
                Close file;
                CopyFile "pc1:/Users/Ignacio/Documents/MATLAB/Copy.txt", "pc1:/Users/Ignacio/Documents/MATLAB/semaphoreB.txt";
                UPDATE:=1;
            ENDIF
        ENDWHILE

        pCurrent:=CRobT(\Tool:=tool0 \WObj:=Wobj_camera);
        pTarget:=Offs(pCurrent, X, Y, Z);
        TurnTarget pTarget, oGoal, RX, RY, RZ;
        MoveJ pTarget, v100, z5, tool0\WObj:=Wobj_camera;
    ENDWHILE
ENDPROC

ENDMODULE
