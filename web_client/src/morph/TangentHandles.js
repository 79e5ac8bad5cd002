// Green tangent handles per feature in the morph view (the paper's Fig. 11): at the A end a
// handle at P1 = P0 + Ta/3, at the B end one at P2 = P3 - Tb/3, each joined to its end by a line,
// and the feature's trajectory drawn as a curve. Dragging a handle moves it in the plane facing
// the camera; on release onChange( feature, { tangent_a, tangent_b } ) is called.

import {
	BufferGeometry, Float32BufferAttribute, Group, Line, LineBasicMaterial, Mesh, MeshBasicMaterial,
	Plane, Raycaster, SphereGeometry, Vector2, Vector3,
} from 'three';
import { bezier3, controlPointsFromTangents, tangentsFromControlPoints } from './bezier.js';

const CURVE_SAMPLES = 32;

export class TangentHandles extends Group {

	constructor( viewport ) {

		super();
		this.viewport = viewport;
		this.features = []; // { feature, p0, p3, p1, p2 } as arrays
		this.size = 0.02;
		this._listeners = [];
		this._drag = null;
		this._handles = [];
		// With many features the handles bury the morph: only the focused feature's (the one under
		// the pointer or last dragged) are drawn solid, the rest faded; every handle stays draggable.
		this.focus = null;
		this.fadeAbove = 4;
		const canvas = viewport.canvas;
		this._onDown = ( e ) => this._pointerDown( e );
		this._onMove = ( e ) => this._pointerMove( e );
		this._onUp = ( e ) => this._pointerUp( e );
		canvas.addEventListener( 'pointerdown', this._onDown, true );
		canvas.addEventListener( 'pointermove', this._onMove );
		canvas.addEventListener( 'pointerup', this._onUp );

	}

	onChange( fn ) {

		this._listeners.push( fn );
		return this;

	}

	setSize( s ) {

		this.size = s;
		return this;

	}

	/** list: [{ feature, a: [x,y,z], b: [x,y,z], tangent_a?, tangent_b? }] (default straight). */
	setFeatures( list ) {

		this.features = list.map( ( f ) => {

			const d = [ 0, 1, 2 ].map( ( k ) => f.b[ k ] - f.a[ k ] );
			const [ p1, p2 ] = controlPointsFromTangents( f.a, f.b, f.tangent_a || d, f.tangent_b || d );
			return { feature: f.feature, p0: f.a.slice(), p3: f.b.slice(), p1, p2 };

		} );
		this._rebuild();
		return this;

	}

	/** The tangents of a feature as the feature file's trajectory entry. */
	tangents( feature ) {

		const f = this.features.find( ( x ) => x.feature === feature );
		if ( ! f ) throw new Error( 'TangentHandles: no feature ' + feature );
		const [ tangent_a, tangent_b ] = tangentsFromControlPoints( f.p0, f.p1, f.p2, f.p3 );
		return { feature, tangent_a, tangent_b };

	}

	/** Client coordinates of a handle ('a' or 'b') of a feature, for tests and tooltips. */
	handleScreenPosition( feature, side ) {

		const f = this.features.find( ( x ) => x.feature === feature );
		if ( ! f ) return null;
		return this.viewport.project( new Vector3().fromArray( side === 'a' ? f.p1 : f.p2 ) );

	}

	/** Draws this feature's handles solid and fades the others (null: all faded when many). */
	focusFeature( feature ) {

		if ( this.focus === feature ) return this;
		this.focus = feature;
		this._applyFocus();
		this.viewport.requestRender();
		return this;

	}

	/** Opacity of a feature's handles: 1 when few features or focused, else faded. */
	opacityOf( feature ) {

		if ( this.features.length <= this.fadeAbove || feature === this.focus ) return 1;
		return 0.22;

	}

	_applyFocus() {

		for ( const f of this.features ) {

			const o = this.opacityOf( f.feature );
			for ( const obj of f.objects || [] ) {

				const base = obj.userData.baseOpacity ?? 1;
				obj.material.transparent = true;
				obj.material.opacity = base * o;

			}

		}

	}

	dispose() {

		const canvas = this.viewport.canvas;
		canvas.removeEventListener( 'pointerdown', this._onDown, true );
		canvas.removeEventListener( 'pointermove', this._onMove );
		canvas.removeEventListener( 'pointerup', this._onUp );
		this._clear();

	}

	_clear() {

		for ( const o of [ ...this.children ] ) {

			this.remove( o );
			o.geometry.dispose();
			o.material.dispose();

		}

		this._handles = [];

	}

	_rebuild() {

		this._clear();
		const green = 0x33dd55;
		for ( const f of this.features ) {

			f.objects = [];
			for ( const side of [ 'a', 'b' ] ) {

				const handle = new Mesh( new SphereGeometry( this.size, 14, 10 ), new MeshBasicMaterial( { color: green, depthTest: false } ) );
				handle.position.fromArray( side === 'a' ? f.p1 : f.p2 );
				handle.renderOrder = 10;
				handle.userData = { feature: f.feature, side };
				this.add( handle );
				this._handles.push( handle );
				const arm = this._line( [ side === 'a' ? f.p0 : f.p3, side === 'a' ? f.p1 : f.p2 ], green );
				handle.userData.arm = arm;
				f.objects.push( handle, arm );

			}

			const end = new Mesh( new SphereGeometry( this.size * 0.7, 10, 8 ), new MeshBasicMaterial( { color: 0xffcc33, depthTest: false } ) );
			end.position.fromArray( f.p0 );
			end.renderOrder = 9;
			this.add( end );
			const end2 = end.clone();
			end2.material = end.material.clone();
			end2.geometry = end.geometry.clone();
			end2.position.fromArray( f.p3 );
			this.add( end2 );
			f.curve = this._line( this._curvePoints( f ), 0xffffff, 0.6 );
			f.curve.userData.baseOpacity = 0.6;
			f.objects.push( end, end2, f.curve );

		}

		this._applyFocus();
		this.viewport.requestRender();

	}

	_curvePoints( f ) {

		const pts = [];
		for ( let i = 0; i <= CURVE_SAMPLES; i ++ ) pts.push( bezier3( f.p0, f.p1, f.p2, f.p3, i / CURVE_SAMPLES ) );
		return pts;

	}

	_line( points, color, opacity = 1 ) {

		const g = new BufferGeometry();
		g.setAttribute( 'position', new Float32BufferAttribute( points.flat(), 3 ) );
		const line = new Line( g, new LineBasicMaterial( { color, depthTest: false, transparent: opacity < 1, opacity } ) );
		line.renderOrder = 8;
		this.add( line );
		return line;

	}

	_ray( e ) {

		const rect = this.viewport.canvas.getBoundingClientRect();
		const ndc = new Vector2( ( e.clientX - rect.left ) / rect.width * 2 - 1, - ( e.clientY - rect.top ) / rect.height * 2 + 1 );
		const ray = new Raycaster();
		ray.setFromCamera( ndc, this.viewport.camera );
		return ray;

	}

	/** Generous hit test in screen space: the nearest handle within 12 px of the pointer, or null. */
	_nearestHandle( e ) {

		let best = null, bestD = 12;
		for ( const h of this._handles ) {

			const s = this.viewport.project( h.position );
			const d = Math.hypot( s.x - e.clientX, s.y - e.clientY );
			if ( d < bestD ) {

				bestD = d;
				best = h;

			}

		}

		return best;

	}

	_pointerDown( e ) {

		if ( ! this.visible || e.button !== 0 || ! this._handles.length ) return;
		const best = this._nearestHandle( e );
		if ( ! best ) return;
		this.focusFeature( best.userData.feature );
		e.stopImmediatePropagation(); // before OrbitControls' own listener on the canvas
		e.preventDefault();
		const normal = new Vector3();
		this.viewport.camera.getWorldDirection( normal );
		this._drag = { handle: best, plane: new Plane().setFromNormalAndCoplanarPoint( normal, best.position ) };
		this.viewport.controls.enabled = false;
		this.viewport.canvas.setPointerCapture( e.pointerId );

	}

	_pointerMove( e ) {

		if ( ! this._drag ) {

			if ( this.visible && this._handles.length > 0 && e.buttons === 0 ) {

				const near = this._nearestHandle( e );
				if ( near ) this.focusFeature( near.userData.feature );

			}

			return;

		}
		const hit = new Vector3();
		if ( ! this._ray( e ).ray.intersectPlane( this._drag.plane, hit ) ) return;
		const { handle } = this._drag;
		const f = this.features.find( ( x ) => x.feature === handle.userData.feature );
		handle.position.copy( hit );
		if ( handle.userData.side === 'a' ) f.p1 = hit.toArray();
		else f.p2 = hit.toArray();
		const arm = handle.userData.arm.geometry.getAttribute( 'position' );
		arm.setXYZ( 1, hit.x, hit.y, hit.z );
		arm.needsUpdate = true;
		const curve = f.curve.geometry.getAttribute( 'position' );
		this._curvePoints( f ).forEach( ( p, i ) => curve.setXYZ( i, p[ 0 ], p[ 1 ], p[ 2 ] ) );
		curve.needsUpdate = true;
		this.viewport.requestRender();

	}

	_pointerUp( e ) {

		if ( ! this._drag ) return;
		const feature = this._drag.handle.userData.feature;
		this._drag = null;
		this.viewport.controls.enabled = true;
		this.viewport.canvas.releasePointerCapture( e.pointerId );
		const t = this.tangents( feature );
		for ( const fn of this._listeners ) fn( feature, t );

	}

}
